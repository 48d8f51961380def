"""Where a run puts what it makes: figures and data files, listed and shown; its output folder's lock and
its report's footer."""

from __future__ import annotations

import sys
import time

from ..errors import StudyError

__all__ = ["save_figure", "add_figure", "output_lock", "mark_unfinished", "run_footer", "LOCK_NAME", "SavedResults"]

#: the lock file a run holds in its output folder
LOCK_NAME = ".sawblade.lock"


def output_lock(out):
    """The lock a run holds on its output folder ``out`` (a ``pathlib.Path``, made if missing) while it writes.

    A second run into the same folder gets a :class:`sawblade.errors.StudyError`
    naming it; the lock is released when the holder ends, however it ends. So
    does a folder that cannot be made (a file there or above it).
    """
    from ..grid import OutputLock

    try:
        out.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        raise StudyError(f"out_dir = {str(out)!r}: is a file, or lies in one; expected a folder (made if "
                         "missing)") from None
    except OSError as error:
        raise StudyError(f"out_dir = {str(out)!r}: cannot make the folder ({error.strerror or error})") from None
    return OutputLock(out / LOCK_NAME, f"another sawblade run is writing into {out}")


def mark_unfinished(out, source):
    """Replace ``out/report.html`` with a page saying that a run of ``source`` (a study or campaign file) started
    writing into ``out`` and has not finished; the run's own report replaces it when the run ends.

    A run rewrites the figures and data files one by one, so a report left from an earlier run would show
    them beside its own numbers once this run stops early (an error, Ctrl-C, a killed process).
    """
    import html

    from ..files import write_text

    started = time.strftime("%Y-%m-%d %H:%M:%S")
    name = html.escape(str(source))
    write_text(out / "report.html",
               "<!DOCTYPE html><html><head><meta charset='utf-8'><title>sawblade: run not finished</title></head>"
               f"<body><h1>Run not finished</h1><p>A sawblade run of {name} started writing into this folder at "
               f"{started} and has not finished: it is still running, or it stopped early (an error, an "
               "interruption). The figures and data files here may be partly from that run and partly from an "
               "earlier one, so no report is shown. Run the same command again: the saved grid points are reused "
               "and the report is written when the run ends.</p></body></html>")


def run_footer(started):
    """The report's last line: version, git commit, run time since ``started`` (``time.perf_counter()`` [s])."""
    from ..version import __version__, git_commit

    commit = git_commit()
    return (f"sawblade {__version__}" + (f", git commit {commit}" if commit else ", git commit not available")
            + f"; run time {time.perf_counter() - started:.1f} s; finished "
            + time.strftime("%Y-%m-%d %H:%M:%S") + ".")


def save_figure(files, path, fig):
    """Save ``fig`` as ``path`` (PNG) and list the file in ``files``; returns the file's name."""
    from ..plots import save

    save(fig, path)
    files.append(path)
    return path.name


def add_figure(section, files, path, fig, caption):
    """Save ``fig`` as ``path`` (PNG), list the file in ``files`` and show it in ``section``.

    Parameters
    ----------
    section : sawblade.report.Section
        The report section the figure belongs to.
    files : list of pathlib.Path
        The files the study wrote (appended to).
    path : pathlib.Path
        Where the figure goes.
    fig : matplotlib.figure.Figure
        The figure (closed once saved).
    caption : str
        Its caption in the report.
    """
    section.figure(save_figure(files, path, fig), caption)


class SavedResults:
    """What became of a section's saved results, said on standard error and kept for its report section.

    Given as the ``log`` of :func:`sawblade.grid.evaluate_grid` (or of a section that reuses saved designs), it
    passes every message on to ``log`` (standard error at the time of writing by default) and keeps them, so
    that the section can state them (:meth:`state`): which saved file was reused, how many points were resumed
    from a journal, or what changed since it was saved and made it be recomputed.
    """

    def __init__(self, log=None):
        self.log = log
        self.lines = []
        self._part = ""

    def write(self, text):
        (sys.stderr if self.log is None else self.log).write(text)
        *done, self._part = (self._part + text).split("\n")
        self.lines += [line for line in done if line.strip()]
        return len(text)

    def flush(self):
        (sys.stderr if self.log is None else self.log).flush()

    def state(self, section, what):
        """Add to ``section`` one sentence on the saved results of ``what`` (a file name): what was said about
        them, or that nothing was saved before (every point computed by this run)."""
        said = self.lines + ([self._part] if self._part.strip() else [])
        section.text("Saved results: " + ("; ".join(said) if said else f"none for {what} in the output folder; "
                                          "every point was computed by this run") + ".")
