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

from .errors import StudyError

__all__ = ["replacing", "write_text", "check_output_file", "check_output_folder", "PARTIAL_MARK"]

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


def _path_text(option, path, what):
    """``path`` as a non-empty string, else a StudyError saying a ``what`` (``"file"``, ``"folder"``) name is needed."""
    try:
        text = os.fspath(path)
    except TypeError:
        raise StudyError(f"{option} {path!r}: expected a {what} name (a str or os.PathLike)") from None
    if isinstance(text, bytes):
        text = os.fsdecode(text)
    if not text.strip():
        raise StudyError(f"{option} {text!r}: expected a {what} name")
    return text


def check_output_file(option, path, netcdf=False):
    """Refuse an output file that cannot be written, before anything is computed; nothing is left behind.

    Parameters
    ----------
    option : str
        How the path was given, to start the message (``"--out"``, ``"path ="``).
    path : str or os.PathLike or None
        The file to be written (None: none, returned as it is).
    netcdf : bool
        Whether NetCDF results go there: an existing file there (or at a name ending ``.nc``) must be NetCDF.

    Returns
    -------
    str or os.PathLike or None
        ``path``.

    Raises
    ------
    StudyError
        For an empty name, a folder, a device, a missing parent folder or one that is a file, an existing
        non-NetCDF file where results go, or a place that cannot be written.
    """
    import tempfile

    if path is None:
        return None
    text = _path_text(option, path, "file")
    target = Path(text)
    if target.is_dir():
        raise StudyError(f"{option} {text!r}: is a folder; expected a file name in an existing folder")
    if target.exists() and not target.is_file():
        raise StudyError(f"{option} {text!r}: is not a regular file (a device, pipe or socket, which writing the "
                         "results would replace or fill); expected a file name")
    folder = target.parent
    if not folder.exists():
        raise StudyError(f"{option} {text!r}: no such folder {str(folder)!r} (the folder must exist)")
    if not folder.is_dir():
        raise StudyError(f"{option} {text!r}: {str(folder)!r} is a file, not a folder")
    try:
        if target.exists():
            with open(target, "ab"):
                pass
            if netcdf or target.suffix == ".nc":
                with open(target, "rb") as stream:
                    magic = stream.read(4)
                if not (magic.startswith(b"CDF") or magic == b"\x89HDF"):
                    raise StudyError(f"{option} {text!r}: exists and is not a NetCDF file (results replace only "
                                     "results; remove it or choose another name)")
        else:
            fd, probe = tempfile.mkstemp(dir=folder, prefix=".sawblade-")
            os.close(fd)
            os.unlink(probe)
    except OSError as error:
        raise StudyError(f"{option} {text!r}: cannot write there ({error.strerror or error})") from None
    return path


def check_output_folder(option, path):
    """Refuse an output folder that cannot be made or written (its parent must exist), before anything is computed.

    Parameters
    ----------
    option : str
        How the path was given, to start the message (``"--out"``, ``"out_dir ="``).
    path : str or os.PathLike
        The folder (made later if missing).

    Returns
    -------
    str or os.PathLike
        ``path``.

    Raises
    ------
    StudyError
        For an empty name, a file (or a link to nothing) there, or what :func:`check_output_file` refuses of
        the folder itself or of its ``report.html``.
    """
    text = _path_text(option, path, "folder")
    target = Path(text)
    if (target.exists() or target.is_symlink()) and not target.is_dir():  # a link to nothing cannot be made a folder
        raise StudyError(f"{option} {text!r}: is a file; expected a folder (made if missing, in an existing folder)")
    if target.is_dir():
        check_output_file(option, str(target / "report.html"))
    else:
        check_output_file(option, text)
    return path
