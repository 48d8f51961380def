"""The output paths of the ``sawblade`` command: each checked before anything is computed (it can be written,
it is no input of the command, a file a NetCDF result replaces is NetCDF), and a file system's refusal while
writing made one line naming the option."""

from __future__ import annotations

import contextlib
import errno

from .errors import StudyError

__all__ = ["outputs_are_not_inputs", "output_file", "FIGURE_FORMATS", "figure_file", "WRITE_ERRORS", "writing",
           "output_folder"]


def outputs_are_not_inputs(args):
    """Refuse an output path that names an input file of the command or another of its outputs (it would destroy it)."""
    from pathlib import Path

    taken = {Path(path).resolve(): option for option, path in
             (("the study file", getattr(args, "file", None)), ("--controller", getattr(args, "controller", None)))
             if path}
    for option in ("out", "plot", "header") if args.command != "run" else ():  # run writes a folder: refused as a file
        path = getattr(args, option, None)
        if path and Path(path).resolve() in taken:
            raise StudyError(f"--{option} {path!r}: is {taken[Path(path).resolve()]} of this command; writing there "
                             "would destroy it (choose another name)")
        taken.update({Path(path).resolve(): f"--{option}"} if path else {})


def output_file(option, path, netcdf=False):
    """Refuse an output file that cannot be written, before anything is computed; nothing is left behind.
    An existing file that NetCDF results (``netcdf``, or a name ending .nc) would replace must be NetCDF."""
    import os
    import tempfile
    from pathlib import Path

    if path is None:
        return None
    if not path.strip():
        raise StudyError(f"{option} {path!r}: expected a file name")
    target = Path(path)
    if target.is_dir():
        raise StudyError(f"{option} {path!r}: is a folder; expected a file name in an existing folder")
    if target.exists() and not target.is_file():
        raise StudyError(f"{option} {path!r}: is not a regular file (a device, pipe or socket, which writing the "
                         "results would replace or fill); expected a file name")
    folder = target.parent
    if not folder.exists():
        raise StudyError(f"{option} {path!r}: no such folder {str(folder)!r} (the folder must exist)")
    if not folder.is_dir():
        raise StudyError(f"{option} {path!r}: {str(folder)!r} is a file, not a folder")
    try:
        if target.exists():
            with open(target, "ab"):
                pass
            if netcdf or target.suffix == ".nc":
                with open(target, "rb") as stream:
                    magic = stream.read(4)
                if not (magic.startswith(b"CDF") or magic == b"\x89HDF"):
                    raise StudyError(f"{option} {path!r}: exists and is not a NetCDF file (results replace only "
                                     "results; remove it or choose another name)")
        else:
            fd, probe = tempfile.mkstemp(dir=folder, prefix=".sawblade-")
            os.close(fd)
            os.unlink(probe)
    except OSError as error:
        raise StudyError(f"{option} {path!r}: cannot write there ({error.strerror or error})") from None
    return path


#: the figure formats matplotlib writes, by the file name's suffix (none: PNG)
FIGURE_FORMATS = ("png", "pdf", "svg", "svgz", "eps", "ps", "jpg", "jpeg", "tif", "tiff", "webp", "gif", "avif", "pgf",
                  "raw", "rgba")


def figure_file(option, path):
    """:func:`output_file` for a figure: its suffix, if any, must be a format matplotlib writes."""
    from pathlib import Path

    suffix = Path(path).suffix.lower().lstrip(".") if path else ""
    if suffix and suffix not in FIGURE_FORMATS:
        raise StudyError(f"{option} {path!r}: .{suffix} is not a figure format (allowed: {', '.join(FIGURE_FORMATS)})")
    return output_file(option, path)


#: the errors of a file system that refuses a write (a full disk or quota, read-only, no permission, I/O)
WRITE_ERRORS = {errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EACCES, errno.EPERM, errno.EIO, errno.EFBIG}


@contextlib.contextmanager
def writing(option, path):
    """Writing ``path`` (given as ``option``): a file system's refusal (a full disk) is one line naming it; any
    other error passes on as it is."""
    try:
        yield
    except OSError as error:
        if error.errno not in WRITE_ERRORS:
            raise
        reason = " ".join(str(error.strerror or error).split())
        raise StudyError(f"{option} {path!r}: cannot write there ({reason[:200]})") from None


def output_folder(option, path):
    """Refuse an output folder that cannot be made or written (its parent must exist)."""
    from pathlib import Path

    if not path.strip():
        raise StudyError(f"{option} {path!r}: expected a folder name")
    target = Path(path)
    if (target.exists() or target.is_symlink()) and not target.is_dir():  # a link to nothing cannot be made a folder
        raise StudyError(f"{option} {path!r}: is a file; expected a folder (made if missing, in an existing folder)")
    if target.is_dir():
        output_file(option, str(target / "report.html"))
    else:
        output_file(option, str(target))
    return path
