"""Better-conditioned realisations: diagonal balancing and real modal forms.

Riccati, Lyapunov and Hamiltonian computations on blade models (frequencies of
1e2-1e4 rad/s, compliances of 1e-4 m/N, very light damping) need a scaled state;
these are the project's ways of getting one, each named by its method.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg

from ..bounds import check_flag
from ..errors import StudyError
from .cache import ArrayCache, eigendecomposition

__all__ = ["balance", "real_modal_transform", "modal_balanced", "modal_scaled"]


def balance(A, B, C, method="gebal", scaling=False):
    """Diagonal state scaling that balances the rows and columns of ``[[A, B], [C, 0]]``.

    Parameters
    ----------
    A, B, C : ndarray
        The realisation.
    method : {"gebal", "tb01id"}
        ``"gebal"``: LAPACK's GEBAL (no permutations) on the padded square matrix,
        by powers of two, so exact in floating point; ``"tb01id"``: SLICOT's TB01ID
        (an input or output matrix with no columns or rows leaves the system as given).
    scaling : bool
        Also return the diagonal of ``T`` (``"gebal"`` only), to scale other
        matrices of the same states alike (the coefficients of an affine family).

    Returns
    -------
    A, B, C : ndarray
        ``T^-1 A T, T^-1 B, C T`` with ``T`` diagonal: every transfer function and
        eigenvalue unchanged.
    t : ndarray
        The diagonal of ``T`` (with ``scaling=True``).
    """
    scaling = check_flag("scaling", scaling)
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    if n == 0:
        return (A, B, C, np.ones(0)) if scaling else (A, B, C)
    if method == "tb01id":
        if scaling:
            raise StudyError("balance: scaling=True needs method = 'gebal'")
        if m == 0 or p == 0:
            return A, B, C
        from slycot import tb01id

        _, As, Bs, Cs, _ = tb01id(n, m, p, 0.0, A.copy(order="F"), B.copy(order="F"), C.copy(order="F"), job="A")
        return As, Bs, Cs
    if method != "gebal":
        raise StudyError(f"balance: method = {method!r}; allowed: 'gebal', 'tb01id'")
    q = max(p, m)
    M = np.zeros((n + q, n + q))
    M[:n, :n], M[:n, n:n + m], M[n:n + p, :n] = A, B, C
    _, (scale, _) = scipy.linalg.matrix_balance(M, permute=False, separate=True)
    t = scale[:n]
    out = A * (t[None, :] / t[:, None]), B / t[:, None], C * t[None, :]
    return (*out, t) if scaling else out


_MODAL = ArrayCache(8)


def real_modal_transform(A, limit):
    """A real transform ``T`` to block-diagonal modal form, and its blocks; None if ill conditioned.

    A complex pair ``lambda = sigma + i omega`` with eigenvector ``v = x + i y``
    gives the columns ``x, y`` and the block ``[[sigma, omega], [-omega, sigma]]``;
    the phase of ``v`` is chosen so that ``x`` and ``y`` are orthogonal. Blocks are
    ordered by ascending ``|lambda|``.

    Parameters
    ----------
    A : ndarray
        Real square matrix.
    limit : float
        Largest accepted condition number of ``T``.

    Returns
    -------
    (T, blocks) or None
        ``blocks``: ``(first column, size)`` of each block.

    Notes
    -----
    The result for equal ``A`` and ``limit`` is computed once (a report asks for the modal form of
    one loop from several sections); the arrays returned must not be modified.
    """
    A = np.asarray(A, dtype=float)
    return _MODAL.get(lambda M: _real_modal_transform(M, limit), A, extra=(float(limit),))


def _real_modal_transform(A, limit):
    n = A.shape[0]
    try:
        lam, V = eigendecomposition(A)     # the decomposition other sections of the same matrix share
    except (np.linalg.LinAlgError, ValueError):
        return None
    if not np.all(np.isfinite(lam)):
        return None
    columns, blocks = [], []
    for k in np.argsort(np.abs(lam), kind="stable"):
        v = V[:, k] / np.linalg.norm(V[:, k])
        if lam[k].imag > 0:
            v = v * np.exp(-0.5j * np.angle(v @ v))
            blocks.append((len(columns), 2))
            columns += [v.real, v.imag]
        elif lam[k].imag == 0:
            blocks.append((len(columns), 1))
            columns.append(v.real)
    if len(columns) != n:
        return None
    T = np.column_stack(columns)
    if not np.all(np.isfinite(T)) or np.linalg.cond(T) > limit:
        return None
    return T, blocks


def modal_balanced(A, B, C, limit=1e7, blocks=False):
    """An equivalent, better scaled realisation and its transform ``x = T x_new``.

    Real modal form (:func:`real_modal_transform`) when the eigenvectors are
    conditioned better than ``limit``, then SLICOT TB01ID's diagonal balancing of
    ``[A B; C 0]``. Returns ``(A, B, C, T)``, and with ``blocks=True`` also the
    modal form's ``(first column, size)`` blocks (the diagonal scaling keeps
    them), None where it was not taken.
    """
    blocks = check_flag("blocks", blocks)
    n = A.shape[0]
    if n == 0:
        return (A, B, C, np.eye(0)) + ((None,) if blocks else ())
    modal = real_modal_transform(A, limit)
    if modal is None:
        T = np.eye(n)
    else:
        T = modal[0]
        A, B, C = np.linalg.solve(T, A @ T), np.linalg.solve(T, B), C @ T
    from slycot import tb01id

    _, A, B, C, scale = tb01id(n, B.shape[1], C.shape[0], 0.0, A.copy(order="F"), B.copy(order="F"),
                               C.copy(order="F"), job="A")
    found = (A, B, C, T * np.asarray(scale)[None, :])
    return found + ((None if modal is None else modal[1],) if blocks else ())


def modal_scaled(A, B, C, limit=1e8, transform=False):
    """An equivalent, better scaled realisation, mode by mode.

    Real modal form when the eigenvectors are conditioned better than ``limit``,
    each mode's block scaled by one factor so that its rows of ``B`` and its
    columns of ``C`` have equal norms (which leaves the block of ``A``
    unchanged); else :func:`balance` with TB01ID. Returns ``(A, B, C)``, and
    with ``transform=True`` also ``T`` with ``x = T x_new`` (``A_new = T^-1 A T``).
    """
    transform = check_flag("transform", transform)
    n = A.shape[0]
    if n == 0:
        return (A, B, C, np.eye(0)) if transform else (A, B, C)
    modal = real_modal_transform(A, limit)
    if modal is None:
        if not transform:
            return balance(A, B, C, method="tb01id")
        if B.shape[1] == 0 or C.shape[0] == 0:
            return A, B, C, np.eye(n)
        from slycot import tb01id

        _, As, Bs, Cs, scale = tb01id(n, B.shape[1], C.shape[0], 0.0, A.copy(order="F"), B.copy(order="F"),
                                      C.copy(order="F"), job="A")
        return As, Bs, Cs, np.diag(np.asarray(scale, dtype=float))
    T, blocks = modal
    A = np.linalg.solve(T, A @ T)
    B = np.linalg.solve(T, B)
    C = C @ T
    d = np.ones(A.shape[0])
    for start, size in blocks:
        nb, nc = np.linalg.norm(B[start:start + size]), np.linalg.norm(C[:, start:start + size])
        if nb > 0 and nc > 0:
            d[start:start + size] = math.sqrt(nb / nc)
    scaled = A * d[None, :] / d[:, None], B / d[:, None], C * d[None, :]
    return scaled + (T * d[None, :],) if transform else scaled
