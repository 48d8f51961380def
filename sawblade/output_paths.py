"""The output paths of the ``sawblade`` command: each checked before anything is computed (it can be written and
replaces only results, :func:`sawblade.files.check_output_file`; it is no input of the command; a figure's
format), and a file system's refusal while writing made one line naming the option."""

from __future__ import annotations

import contextlib
import errno

from .errors import StudyError
from .files import check_output_file

__all__ = ["outputs_are_not_inputs", "FIGURE_FORMATS", "figure_file", "WRITE_ERRORS", "writing"]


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


#: the figure formats matplotlib writes, by the file name's suffix (none: PNG)
FIGURE_FORMATS = ("png", "pdf", "svg", "svgz", "eps", "ps", "jpg", "jpeg", "tif", "tiff", "webp", "gif", "avif", "pgf",
                  "raw", "rgba")


def figure_file(option, path):
    """:func:`~sawblade.files.check_output_file` for a figure: its suffix, if any, must be a format matplotlib writes, and an existing
    file it would replace an image (``--plot notes``, without a suffix, would write a PNG over the notes)."""
    from pathlib import Path

    suffix = Path(path).suffix.lower().lstrip(".") if path else ""
    if suffix and suffix not in FIGURE_FORMATS:
        raise StudyError(f"{option} {path!r}: .{suffix} is not a figure format (allowed: {', '.join(FIGURE_FORMATS)})")
    return check_output_file(option, path, replaces=None if suffix in ("raw", "rgba") else "figure")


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
