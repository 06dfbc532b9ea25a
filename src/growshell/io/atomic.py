"""All-or-nothing output directories that never destroy a user's data.

A run writes everything into a hidden temporary sibling of its output directory and moves
it into place only when every file has been written, so an interrupted or failed run never
leaves a half-written output behind and never damages an older one.

growshell deletes or replaces only what it wrote itself. Every output directory carries a
marker file, :data:`MARKER` (``.growshell.json``: the growshell version, the command that
wrote it and the list of files it wrote). An existing directory ``--out DIR`` is replaced
only when

- it is empty, or
- its marker names the same command and it holds no file that growshell did not write, or
- ``force`` is given,

and never (not even with ``force``) when it is the current directory, a parent of it, or
contains (at any depth) one of the ``protect`` paths, e.g. the case file being read.
"""

from __future__ import annotations

import contextlib
import json
import os
import secrets
import shutil
from collections.abc import Iterable, Iterator
from pathlib import Path

from growshell.errors import GrowshellError

#: Name of the marker file in every output directory growshell writes.
MARKER = ".growshell.json"


class OutputExistsError(GrowshellError, FileExistsError):
    """The output path exists and may not be replaced."""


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
        Replace an existing directory that is not a previous output of ``command``.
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
    where = final.resolve()
    for path in (Path.cwd(), *(Path(p) for p in protect)):
        kept = path.resolve()
        if where == kept or where in kept.parents:
            what = "the current directory" if kept == Path.cwd().resolve() else str(path)
            raise OutputExistsError(f"{final}: holds {what}; growshell never replaces it "
                                    f"(not even with --force): choose another output directory")
    if not os.path.lexists(final):
        return
    if final.is_symlink() or not final.is_dir():
        raise OutputExistsError(f"{final}: exists and is not a directory; not replacing it")
    if force or _is_own_output(final, command):
        return
    raise OutputExistsError(f"{final}: exists and is not an earlier output of 'growshell {command}' "
                            f"(or holds files growshell did not write); choose another directory "
                            f"or use --force")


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


def _is_own_output(directory: Path, command: str) -> bool:
    """Empty, or marked as written by ``command`` and holding nothing but what it wrote."""
    present = _files_below(directory)
    if not present and not any(directory.iterdir()):
        return True
    try:
        marker = json.loads((directory / MARKER).read_text(encoding="utf-8"))
        written = set(marker["files"]) | {MARKER}
        same = marker.get("command") == command and "growshell" in marker
    except (OSError, ValueError, KeyError, TypeError):
        return False
    return same and set(present) <= written


def check_new_file(path: str | os.PathLike, text: str, *, force: bool = False,
                   what: str = "the text to write") -> bool:
    """Whether ``path`` must be written to hold ``text``; raise where that may not be done.

    A missing path is written; a file already holding exactly ``text`` counts as
    growshell's own and is left as it is (False); another file is replaced only with
    ``force``, and anything but a file never.

    Raises
    ------
    OutputExistsError
        ``path`` exists and differs from ``what`` (and ``force`` is off, or it is no file).
    """
    path = Path(path)
    if not os.path.lexists(path):
        return True
    try:
        if path.is_file() and path.read_text(encoding="utf-8") == text:
            return False
    except (OSError, UnicodeDecodeError):
        pass
    if force and path.is_file():
        return True
    raise OutputExistsError(f"{path} exists and differs from {what} (use --force to overwrite)")


def write_new_file(path: str | os.PathLike, text: str, *, force: bool = False) -> Path:
    """Write ``text`` to ``path`` atomically where :func:`check_new_file` allows it."""
    path = Path(path)
    if not check_new_file(path, text, force=force):
        return path
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.parent / f".{path.name}.tmp-{secrets.token_hex(4)}"
    try:
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
    return path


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
