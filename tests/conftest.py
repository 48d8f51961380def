"""Test configuration.

The suite solves many small dense problems; OpenBLAS threads only add
contention there (on a busy 2-core machine small products ran a thousand
times slower), so the tests use one BLAS thread. This must be set before numpy
is first imported.
"""

import os
import sys

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MPLBACKEND", "Agg")
sys.path.insert(0, os.path.dirname(__file__))  # the exact reference solvers live beside the tests


def pytest_collection_modifyitems(config, items):
    """Run the tests marked ``slow`` first, each module's tests kept together.

    With ``--dist worksteal`` (pyproject's addopts) each worker starts on its half of
    the suite and an idle worker takes tests from the end of a busy one's queue, so the
    long tests must come first to keep two workers busy to the end. The order is stable
    otherwise, and a module's tests stay together so its module-scoped fixtures are
    built once per worker.
    """
    rank = {}
    for item in items:
        module = getattr(item, "module", None)
        rank.setdefault(module, (len(rank), False))
        if item.get_closest_marker("slow"):
            rank[module] = (rank[module][0], True)
    items.sort(key=lambda item: (not rank[getattr(item, "module", None)][1], rank[getattr(item, "module", None)][0],
                                 item.get_closest_marker("slow") is None))
