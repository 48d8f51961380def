"""Progress on standard error: a tqdm bar that redraws itself while a long step runs, or nothing.

Light (tqdm alone), so that the campaign's main process can show one while its
workers' server imports the analyses.
"""

from __future__ import annotations

import functools
import sys
import threading

from .bounds import check_flag

__all__ = ["HEARTBEAT", "check_progress", "progress_bar"]


class _NoBar:
    """What :func:`progress_bar` gives when no bar is asked for."""

    def update(self, n=1):
        pass

    def close(self):
        pass


def check_progress(progress):
    """``progress`` if it is a progress option: True, False, None or a bar's title (a str), else a one-line
    :class:`~sawblade.errors.StudyError` naming it (before, any object stood for True or False by its truth)."""
    return check_flag("progress", progress, none=True, title=True)


def progress_bar(progress, default, total=None, unit="pt"):
    """A tqdm bar on standard error, or an object that draws nothing.

    Parameters
    ----------
    progress : bool, str or None
        False or None: no bar; True: a bar titled ``default``; a string: the
        bar's title (a study and its stage, ``"study: stage: open loop"``).
    default : str
        The title when ``progress`` is True.
    total : int, optional
        Steps expected (None: a counter).
    unit : str
        What one step is.
    """
    if not check_progress(progress):
        return _NoBar()
    desc = progress if isinstance(progress, str) else default
    return _beating_bar()(total=total, desc=desc, unit=unit, file=sys.stderr, leave=False)


#: Seconds between a bar's redraws while its step runs (its elapsed time moves on: no silent stretch).
HEARTBEAT = 1.0


@functools.lru_cache(maxsize=None)
def _beating_bar():
    """The tqdm bar class that redraws itself every :data:`HEARTBEAT` seconds until it is closed.

    One step may take many seconds (a certificate, a synthesis); the redraw
    shows the stage still running, with its elapsed time, between updates.
    """
    from tqdm.auto import tqdm

    class BeatingBar(tqdm):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            self._stopped = threading.Event()
            threading.Thread(target=self._beat, name="progress-heartbeat", daemon=True).start()

        def _beat(self):
            while not self._stopped.wait(HEARTBEAT):
                try:
                    self.refresh()
                except Exception:  # noqa: BLE001 -- a bar torn down under the redraw: stop redrawing
                    return

        def close(self):
            self._stopped.set()
            super().close()

    return BeatingBar
