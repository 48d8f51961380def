"""What a campaign's worker processes would each import: imported once, by the process they are forked from.

:func:`sawblade.studies.campaign.worker_context` names this module to
multiprocessing's fork server, which imports it before it forks any worker, so
that every worker starts with the analyses, python-control and matplotlib
loaded (3-6 s of CPU each on a 2-core machine) instead of importing them again.
dask is hidden first, as in :func:`sawblade.studies.campaign.start_worker`: a
worker runs its study in its own process, and xarray and pint look for dask
as they load (0.5 s). Nothing here computes.
"""

from ..optional import hide

hide("dask")

import control  # noqa: E402,F401  (python-control and slycot: the designs)

from .. import plots, plots_robust  # noqa: E402,F401
from . import certified, designs, envelope, grids, placement, run, scheduled, sections, startup  # noqa: E402,F401

plots.pyplot()   # matplotlib with the backend the figures are drawn with
