"""Output files replaced whole or not at all.

Every file a command or a run writes for the user (NetCDF data, figures, the
report, ``K.json``, C headers) goes through :func:`replacing`: the writer
writes a temporary file in the target's folder, which replaces the target
(``os.replace``, atomic on one file system) only once it is complete. A writer
that fails half way (a full disk, an interrupt, an exception) leaves the old
file as it was and no temporary file behind.
"""

from __future__ import annotations

import contextlib
import os
import secrets
import stat
from pathlib import Path

__all__ = ["replacing", "write_text", "PARTIAL_MARK"]

#: in the name of every temporary file :func:`replacing` makes (``.NAME.PID.TOKEN.partial.SUFFIX``)
PARTIAL_MARK = ".partial"


@contextlib.contextmanager
def replacing(path):
    """``with replacing(path) as temporary:`` write the file ``temporary``; on a normal exit it replaces ``path``.

    The temporary file is a new name in ``path``'s folder (a symbolic link's target's folder: the link is kept)
    ending in ``path``'s suffix, so that writers that read the format off the name see the same one. It is
    not made here: the writer creates it, with the permissions files get (those of the file it replaces, where
    one exists). On any exception it is removed and ``path`` is untouched.

    Parameters
    ----------
    path : str or os.PathLike
        The file to write.

    Yields
    ------
    pathlib.Path
        Where to write.
    """
    target = Path(os.path.realpath(path)) if os.path.islink(path) else Path(path)
    temporary = target.with_name(f".{target.name}.{os.getpid()}.{secrets.token_hex(4)}{PARTIAL_MARK}{target.suffix}")
    try:
        yield temporary
        if not temporary.exists():
            raise FileNotFoundError(f"{temporary}: the writer made no file")
        with contextlib.suppress(OSError):
            os.chmod(temporary, stat.S_IMODE(os.stat(target).st_mode))
        _sync(temporary)
        os.replace(temporary, target)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(temporary)
        raise


def write_text(path, text):
    """Write ``text`` (UTF-8) as the file ``path`` through :func:`replacing`; returns ``path``."""
    with replacing(path) as temporary, open(temporary, "w", encoding="utf-8") as stream:
        stream.write(text)
    return path


def _sync(path):
    """The file's data on disk before it replaces another (a crash then leaves the old file or the whole new one)."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
