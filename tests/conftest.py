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
