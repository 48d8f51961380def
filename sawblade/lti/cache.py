"""Results of expensive matrix functions kept for the same matrices (by content, not identity).

A report asks for the poles, the modal form or the Schur form of one loop
from several sections; :class:`ArrayCache` hands back the result computed for
equal arrays (same shape, dtype and bytes) instead of computing it again, so
the numbers are the same as without it. Bounded: the oldest entries go first.
"""

from __future__ import annotations

import hashlib
import threading
from collections import OrderedDict

import numpy as np
import scipy.linalg

__all__ = ["ArrayCache", "array_key", "eigenvalues", "poles", "eigendecomposition", "complex_schur"]


def array_key(*arrays):
    """A hashable key for the contents of some arrays (shape, dtype and a digest of the bytes)."""
    parts = []
    for a in arrays:
        a = np.ascontiguousarray(a)
        parts.append((a.shape, a.dtype.str, hashlib.blake2b(a.tobytes(), digest_size=16).digest()))
    return tuple(parts)


def _arrays(value):
    """A result's arrays: itself, or the members of a tuple, that are arrays."""
    return [item for item in (value if isinstance(value, tuple) else (value,)) if isinstance(item, np.ndarray)]


def _nbytes(value):
    """Bytes held by a result's arrays (an array, or a tuple of them)."""
    return sum(item.nbytes for item in _arrays(value))


def _owned(value, arrays):
    """``value`` with any array that shares memory with an input replaced by a copy (kept apart from the
    caller's arrays, which stay writeable and may change after the call)."""
    inputs = [a for a in arrays if isinstance(a, np.ndarray)]

    def own(item):
        if isinstance(item, np.ndarray) and any(np.shares_memory(item, a) for a in inputs):
            return item.copy()
        return item

    if not isinstance(value, tuple):
        return own(value)
    items = [own(item) for item in value]
    if all(a is b for a, b in zip(items, value)):
        return value
    return value._make(items) if hasattr(value, "_make") else tuple(items)   # a named tuple stays one


class ArrayCache:
    """``get(compute, *arrays)``: ``compute(*arrays)``, computed once for equal arrays (at most ``size`` kept,
    and, with ``max_bytes``, no more than that many bytes of their arrays but the newest).

    Results are returned as stored, their arrays made read-only: a caller that would modify one in place
    (and so every later caller's result) gets an error instead.
    """

    def __init__(self, size=16, max_bytes=None):
        self.size = int(size)
        self.max_bytes = None if max_bytes is None else int(max_bytes)
        self._items = OrderedDict()
        self._bytes = 0
        self._lock = threading.Lock()

    def get(self, compute, *arrays, extra=()):
        key = (array_key(*arrays), extra)
        with self._lock:
            if key in self._items:
                self._items.move_to_end(key)
                return self._items[key][0]
        value = _owned(compute(*arrays), arrays)
        for item in _arrays(value):
            item.flags.writeable = False
        with self._lock:
            if key not in self._items:
                size = _nbytes(value)
                self._items[key] = (value, size)
                self._bytes += size
            while len(self._items) > self.size or (self.max_bytes is not None and len(self._items) > 1
                                                   and self._bytes > self.max_bytes):
                self._bytes -= self._items.popitem(last=False)[1][1]
        return value

    def clear(self):
        with self._lock:
            self._items.clear()
            self._bytes = 0


#: the eigenvalues of the state matrices a report asks about from several sections (a loop's poles)
_EIGENVALUES = ArrayCache(8)


def eigenvalues(A):
    """The eigenvalues of a square matrix (``numpy.linalg.eigvals``), computed once per content; a copy.

    For the poles of a loop that several sections ask for (its design, its margins, its responses):
    the same numbers as one call, at the cost of one.
    """
    A = np.asarray(A)
    if not A.size:
        return np.zeros(0, dtype=complex)
    return _EIGENVALUES.get(np.linalg.eigvals, A).copy()


def poles(system):
    """A python-control system's ``poles()``; a state-space system's (numpy's eigenvalues of its state
    matrix, complex) from :func:`eigenvalues`, computed once per state matrix."""
    import control as ct

    return eigenvalues(system.A).astype(complex) if isinstance(system, ct.StateSpace) else system.poles()


#: the eigendecompositions of the (state-scaled) loops and plants that several sections decompose: a design's
#: margin, the loop's margins, responses and noise norms; the plant's band check, responses, robustness grid
#: points and H2 curves (a grid's points are met again by the H2 curves over the same load, after the other
#: grids: up to 32 kept within 192 MiB, about 30 of a 600-state matrix)
_DECOMPOSITIONS = ArrayCache(32, max_bytes=192 * 2 ** 20)


def _eig(A):
    return scipy.linalg.eig(A, check_finite=False)


def eigendecomposition(A):
    """``(lam, V)``: the eigenvalues and right eigenvectors of a square matrix (``scipy.linalg.eig``),
    computed once per content.

    The same numbers as one call of :func:`scipy.linalg.eig` on ``A``; the arrays are those stored,
    read-only (take a copy to change them).
    """
    return _DECOMPOSITIONS.get(_eig, np.asarray(A))


#: the complex Schur forms of the (state-scaled) realisations whose responses are swept: the full H-infinity
#: route's realisation and its copy with the outputs scaled by the first lower bound (balanced to the same
#: state matrix) share one, as do the routes of a loop met again
_SCHUR_FORMS = ArrayCache(8)


def _complex_schur(A):
    return scipy.linalg.schur(A, output="complex")


def complex_schur(A):
    """``(T, Z)``: the complex Schur form ``A = Z T Z^H`` of a square matrix (``scipy.linalg.schur`` with
    ``output="complex"``), computed once per content.

    The same numbers as one call; the arrays are those stored, read-only.
    """
    return _SCHUR_FORMS.get(_complex_schur, np.asarray(A))
