"""All-or-nothing output directories.

A run writes everything into a hidden temporary sibling of its output directory and
moves it into place only when every file has been written, so an interrupted or failed
run never leaves a half-written ``final`` behind and never damages an older one.
"""

from __future__ import annotations

import contextlib
import os
import secrets
import shutil
from collections.abc import Iterator
from pathlib import Path

from growshell.errors import GrowshellError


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
    raise FileExistsError(f"cannot find a free name for a sibling of {final}")


@contextlib.contextmanager
def atomic_output_dir(final: str | os.PathLike, overwrite: bool = True) -> Iterator[Path]:
    """Write a directory completely or not at all.

    Parameters
    ----------
    final : path-like
        The directory to produce.  Missing parent directories are created.
    overwrite : bool
        Whether an existing ``final`` directory may be replaced.  When False and
        ``final`` exists, :class:`OutputExistsError` is raised before anything is written
        (and again at the end, should ``final`` have appeared meanwhile).

    Yields
    ------
    pathlib.Path
        A new, empty temporary directory ``.{final.name}.tmp-XXXXXXXX`` next to
        ``final`` (same parent, hence the same file system) to write into.

    Raises
    ------
    OutputExistsError
        ``final`` exists and ``overwrite`` is False, or ``final`` exists and is not a
        directory (a file is never replaced).

    Notes
    -----
    On normal exit of the ``with`` block the temporary directory becomes ``final``: an
    existing ``final`` is first renamed aside (``.{name}.old-XXXXXXXX``), the temporary
    directory is renamed into place and the old one is then removed; if the second
    rename fails, the old directory is put back.  On any exception, ``KeyboardInterrupt``
    and ``SystemExit`` included, the temporary directory is removed, ``final`` is left
    untouched and the exception propagates.
    """
    final = Path(final)
    if final.name in ("", ".", ".."):
        raise ValueError(f"output directory needs a proper name, got {str(final)!r}")
    _check_replaceable(final, overwrite)
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = _fresh_sibling(final, "tmp", create=True)
    try:
        yield tmp
        _check_replaceable(final, overwrite)
        _replace(tmp, final)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def _check_replaceable(final: Path, overwrite: bool) -> None:
    if not os.path.lexists(final):
        return
    if not final.is_dir():
        raise OutputExistsError(f"{final}: exists and is not a directory; not replacing it")
    if not overwrite:
        raise OutputExistsError(f"{final}: output directory exists (overwriting is off)")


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
    if old.is_symlink():
        old.unlink()
    else:
        shutil.rmtree(old, ignore_errors=True)
