"""All-or-nothing output directories that never destroy a user's data.

A run writes everything into a hidden temporary sibling of its output directory and moves
it into place only when every file has been written, so an interrupted or failed run never
leaves a half-written output behind and never damages an older one.

growshell deletes or replaces only what it wrote itself. Every output directory carries a
marker file, :data:`MARKER` (``.growshell.json``: the growshell version, the command that
wrote it and the list of files it wrote). An existing directory ``--out DIR`` is replaced
only when

- it is empty, or
- its marker lists every file and directory in it (nothing growshell did not write) and
  names the same command, or another command and ``force`` is given.

A directory holding anything its marker does not list (a user's file, an empty directory,
another growshell output in a subdirectory), or with no marker at all, is never replaced,
not even with ``force``: the refusal names the first foreign entry. Nor is the current
directory, a parent of it, or a directory containing (at any depth) one of the ``protect``
paths, e.g. the case file being read.

Single files (the case files ``growshell examples`` writes) follow the same rule through
:data:`FILES_MARKER`, which records the SHA-256 of every file growshell wrote into a
directory: a file is replaced only while it still holds what growshell wrote there.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import secrets
import shutil
from collections.abc import Iterable, Iterator
from pathlib import Path

from growshell.errors import GrowshellError

#: Name of the marker file in every output directory growshell writes.
MARKER = ".growshell.json"

#: Name of the marker of single files written into a directory (``growshell examples``).
FILES_MARKER = ".growshell-files.json"


class OutputExistsError(GrowshellError, FileExistsError):
    """The output path exists and may not be replaced.

    ``forceable``: the path is growshell's own earlier output, which ``force`` replaces; the
    message then ends with the remedy in the caller's terms, ``force=True`` from Python
    (``str``) and ``--force`` on the command line (:meth:`command_line_message`).
    """

    def __init__(self, message: str, *, forceable: bool = False):
        self.message, self.forceable = message, forceable
        super().__init__(message)

    def __str__(self) -> str:
        return self._with_remedy("pass force=True")

    def command_line_message(self) -> str:
        return self._with_remedy("use --force")

    def _with_remedy(self, remedy: str) -> str:
        return f"{self.message}; {remedy} to replace it" if self.forceable else self.message


def _fresh_sibling(final: Path, tag: str, create: bool) -> Path:
    """Return an unused hidden sibling ``.{final.name}.{tag}-XXXXXXXX`` of ``final``.

    With ``create`` the directory is made (with the permissions the umask allows, unlike
    ``tempfile.mkdtemp``, which makes private 0o700 directories).
    """
    for _ in range(100):
        candidate = final.parent / f".{final.name}.{tag}-{secrets.token_hex(4)}"
        if not create:
            if not os.path.lexists(candidate):
                return candidate
            continue
        try:
            candidate.mkdir()
        except FileExistsError:
            continue
        return candidate
    raise OutputExistsError(f"{final}: cannot find a free name for a temporary sibling")


@contextlib.contextmanager
def atomic_output_dir(final: str | os.PathLike, *, command: str, force: bool = False,
                      protect: Iterable[str | os.PathLike] = ()) -> Iterator[Path]:
    """Write a directory completely or not at all, replacing only growshell's own output.

    Parameters
    ----------
    final : path-like
        The directory to produce. Missing parent directories are created.
    command : str
        What writes it (``"design"``, ``"simulate"``): recorded in the marker; an existing
        output of another command is not replaced without ``force``.
    force : bool
        Also replace an earlier output of another command (still only when its marker lists
        everything in it).
    protect : iterable of path-like
        Paths that must survive (the case file): a directory holding one is never replaced.

    Yields
    ------
    pathlib.Path
        A new, empty temporary directory ``.{final.name}.tmp-XXXXXXXX`` next to ``final``
        (same parent, hence the same file system) to write into.

    Raises
    ------
    OutputExistsError
        ``final`` may not be replaced (see the module docstring); raised before anything is
        written, and again at the end should ``final`` have changed meanwhile.

    Notes
    -----
    On normal exit the marker is written and the temporary directory becomes ``final``: an
    existing ``final`` is first renamed aside, the new one renamed into place and the old
    one removed; if the second rename fails the old directory is put back. On any
    exception, ``KeyboardInterrupt`` included, the temporary directory is removed, ``final``
    is left untouched and the exception propagates.
    """
    final = Path(final)
    protect = tuple(protect)
    check_output_dir(final, command=command, force=force, protect=protect)
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = _fresh_sibling(final, "tmp", create=True)
    try:
        yield tmp
        _write_marker(tmp, command)
        check_output_dir(final, command=command, force=force, protect=protect)
        _replace(tmp, final)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def check_output_dir(final: str | os.PathLike, *, command: str, force: bool = False,
                     protect: Iterable[str | os.PathLike] = ()) -> None:
    """Raise :class:`OutputExistsError` unless ``final`` may become a new output of ``command``.

    The rules of :func:`atomic_output_dir`; call it before long work to fail at once.
    """
    final = Path(final)
    if final.name in ("", ".", ".."):
        raise OutputExistsError(f"{final}: the output directory needs a name of its own "
                                f"(growshell writes a new directory there)")
    _refuse_protected(final, protect)
    if not os.path.lexists(final):
        return
    if final.is_symlink() or not final.is_dir():
        raise OutputExistsError(f"{final}: exists and is not a directory; not replacing it")
    if not any(final.iterdir()):
        return
    marker = _read_marker(final)
    foreign = _foreign_entries(final, None if marker is None else set(marker["files"]))
    if foreign:
        raise OutputExistsError(f"{final}: holds {foreign[0]}, which growshell did not write; "
                                f"growshell never removes it (not even with --force or force=True): "
                                f"move it away or choose another output directory")
    if marker["command"] != command and not force:
        raise OutputExistsError(f"{final}: is an earlier output of 'growshell {marker['command']}', "
                                f"not of 'growshell {command}'", forceable=True)


def _refuse_protected(final: Path, protect: Iterable[str | os.PathLike]) -> None:
    """Refuse ``final`` when it is, or holds, the current directory or one of the ``protect`` inputs."""
    where = final.resolve()
    for path in (Path.cwd(), *(Path(p) for p in protect)):
        kept = path.resolve()
        if where != kept and where not in kept.parents:
            continue
        what = "the current directory" if kept == Path.cwd().resolve() else f"an input of this run ({path})"
        relation = "is" if where == kept else "holds"
        raise OutputExistsError(f"{final}: {relation} {what}; growshell never replaces it "
                                f"(not even with --force): choose another output directory")


def _read_marker(directory: Path) -> dict | None:
    """The marker of ``directory`` (``command``, ``files``), or None when missing or malformed."""
    try:
        marker = json.loads((directory / MARKER).read_text(encoding="utf-8"))
        files, command = marker["files"], marker["command"]
    except (OSError, ValueError, KeyError, TypeError):
        return None
    if "growshell" not in marker or not isinstance(command, str) or not isinstance(files, list) \
            or not all(isinstance(f, str) for f in files):
        return None
    return marker


def _foreign_entries(directory: Path, written: set[str] | None) -> list[str]:
    """Entries below ``directory`` (relative, POSIX, sorted; directories with a trailing ``/``)
    that growshell did not write: files and links not in ``written``, directories that hold
    none of the ``written`` files. Without a marker (``None``) every entry is foreign."""
    if written is None:
        return sorted(p.name + ("/" if p.is_dir() and not p.is_symlink() else "") for p in directory.iterdir())
    written = written | {MARKER}
    parents = {parent.as_posix() for f in written for parent in Path(f).parents}
    foreign = []
    for root, dirs, files in os.walk(directory):
        rel = Path(root).relative_to(directory)
        foreign += [(rel / name).as_posix() for name in files if (rel / name).as_posix() not in written]
        for name in dirs:
            entry = (rel / name).as_posix()
            link = (Path(root) / name).is_symlink()
            if (link and entry not in written) or (not link and entry not in parents):
                foreign.append(entry + ("" if link else "/"))
        dirs[:] = [d for d in dirs if (rel / d).as_posix() in parents]  # foreign ones named once
    return sorted(foreign)


def _files_below(directory: Path) -> list[str]:
    """Paths (relative, POSIX) of every file and link below ``directory``, sorted."""
    found = []
    for root, dirs, files in os.walk(directory):
        rel = Path(root).relative_to(directory)
        found += [(rel / name).as_posix() for name in files]
        found += [(rel / name).as_posix() for name in dirs if (Path(root) / name).is_symlink()]
    return sorted(found)


def _write_marker(directory: Path, command: str) -> None:
    from growshell import __version__

    files = [f for f in _files_below(directory) if f != MARKER]
    marker = {"growshell": __version__, "command": command, "files": files}
    (directory / MARKER).write_text(json.dumps(marker, indent=1) + "\n", encoding="utf-8")


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _files_written(directory: Path) -> dict[str, str]:
    """``{file name: sha256}`` of the single files growshell wrote into ``directory``."""
    try:
        record = json.loads((directory / FILES_MARKER).read_text(encoding="utf-8"))["files"]
    except (OSError, ValueError, KeyError, TypeError):
        return {}
    return record if isinstance(record, dict) else {}


def check_new_file(path: str | os.PathLike, text: str, *, force: bool = False,
                   what: str = "the text to write") -> bool:
    """Whether ``path`` must be written to hold ``text``; raise where that may not be done.

    A missing path is written; a file already holding exactly ``text`` counts as
    growshell's own and is left as it is (False); a file that still holds what growshell
    wrote there earlier (:data:`FILES_MARKER`) is replaced with ``force``; anything else (a
    user's file, a file edited since, anything but a file) never.

    Raises
    ------
    OutputExistsError
        ``path`` exists, differs from ``what`` and may not be replaced.
    """
    path = Path(path)
    if not os.path.lexists(path):
        return True
    try:
        data = path.read_bytes() if path.is_file() and not path.is_symlink() else None
    except OSError:
        data = None
    if data is not None and data == text.encode("utf-8"):
        return False
    if data is None or _files_written(path.parent).get(path.name) != _sha256(data):
        raise OutputExistsError(f"{path} exists, differs from {what} and was not written by growshell "
                                f"(or was edited since); growshell never replaces it (not even with "
                                f"--force or force=True): move it away or choose another directory")
    if force:
        return True
    raise OutputExistsError(f"{path} exists and differs from {what} (growshell wrote an earlier version)",
                            forceable=True)


def write_new_file(path: str | os.PathLike, text: str, *, force: bool = False) -> Path:
    """Write ``text`` to ``path`` atomically where :func:`check_new_file` allows it, and record
    it in the directory's :data:`FILES_MARKER`."""
    path = Path(path)
    if not check_new_file(path, text, force=force):
        return path
    path.parent.mkdir(parents=True, exist_ok=True)
    _write_atomically(path, text)
    from growshell import __version__

    record = {**_files_written(path.parent), path.name: _sha256(text.encode("utf-8"))}
    marker = {"growshell": __version__, "files": dict(sorted(record.items()))}
    _write_atomically(path.parent / FILES_MARKER, json.dumps(marker, indent=1) + "\n")
    return path


def _write_atomically(path: Path, text: str) -> None:
    tmp = path.parent / f".{path.name}.tmp-{secrets.token_hex(4)}"
    try:
        tmp.write_bytes(text.encode("utf-8"))
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def _replace(tmp: Path, final: Path) -> None:
    """Move ``tmp`` to ``final``, replacing an existing directory ``final``."""
    if not os.path.lexists(final):
        os.rename(tmp, final)
        return
    old = _fresh_sibling(final, "old", create=False)
    os.rename(final, old)
    try:
        os.rename(tmp, final)
    except BaseException:
        os.rename(old, final)
        raise
    shutil.rmtree(old, ignore_errors=True)
