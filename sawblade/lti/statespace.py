"""State-space data: one way to get ``(A, B, C, D)`` out of a system and one way to make a system.

Every function here takes python-control systems (``StateSpace`` or
``TransferFunction``, continuous time) or plain arrays; frequencies are in rad/s.
"""

from __future__ import annotations

import math

import numpy as np

from ..bounds import brief, check_flag
from ..errors import StudyError

__all__ = ["matrices", "check_realisation", "proper", "same_shape", "norm1", "lu_factor", "static_gain", "as_statespace", "evaluate", "statespace", "format_eigenvalue",
           "format_eigenvalues", "describe_mode", "smallest_eigenpairs", "series_matrices", "block_diagonal"]


def matrices(sys, name="system", continuous=True):
    """``(A, B, C, D)`` as float arrays of an LTI system, or of a static gain matrix.

    ``continuous=False`` also accepts discrete-time systems.

    Raises
    ------
    StudyError
        For a discrete-time system (unless ``continuous=False``), an improper transfer function, matrices with
        NaN or infinite entries, or anything that is neither a python-control system nor a numeric matrix (the
        message names ``name``).
    """
    import control as ct

    continuous = check_flag("continuous", continuous)
    if isinstance(sys, ct.LTI):
        dt = sys.dt
        if continuous and dt not in (0, None):
            raise StudyError(f"{name} is a discrete-time system (dt = {dt}); only continuous time is supported")
        if not isinstance(sys, ct.StateSpace):
            proper(sys, name)
        ss = sys if isinstance(sys, ct.StateSpace) else ct.ss(sys)
        A, B, C, D = (np.array(M, dtype=float) for M in (ss.A, ss.B, ss.C, ss.D))
        n = A.shape[0]
        A, B, C, D = (A.reshape(n, n), B.reshape(n, ss.ninputs), C.reshape(ss.noutputs, n),
                      D.reshape(ss.noutputs, ss.ninputs))
    else:
        try:
            D = None if sys is None or isinstance(sys, (str, bytes)) else np.atleast_2d(np.asarray(sys, dtype=float))
        except (TypeError, ValueError):
            D = None
        if D is None or D.ndim != 2:
            raise StudyError(f"{name} must be a python-control StateSpace or TransferFunction, or a gain matrix; "
                             f"got {type(sys).__name__}")
        p, m = D.shape
        A, B, C = np.zeros((0, 0)), np.zeros((0, m)), np.zeros((p, 0))
    for label, M in zip("ABCD", (A, B, C, D)):
        if not np.all(np.isfinite(M)):
            raise StudyError(f"{name} has a NaN or infinite entry in its {label} matrix; its state-space matrices "
                             "must be finite")
    return A, B, C, D


def check_realisation(A, B, C, D, name="system"):
    """``(A, B, C, D)`` as 2-D float arrays if their sizes fit together, else a one-line :class:`StudyError`.

    ``A`` is ``n x n``, ``B`` ``n x m``, ``C`` ``p x n`` and ``D`` ``p x m`` (``n`` may be 0). Before, a
    matrix of the wrong size ended in a broadcasting ``ValueError`` or an ``IndexError`` of numpy's, or (a
    ``D`` of another size) in a response of the wrong shape without a word.

    Parameters
    ----------
    A, B, C, D : array_like
        The state-space matrices (entries not checked: see :func:`matrices`).
    name : str
        What they realise, in messages (``"frequency_model"``).

    Raises
    ------
    StudyError
        Naming ``name``, the matrix, its size and the size the others call for; or a matrix that is not numeric.
    """
    arrays = []
    for label, M in zip("ABCD", (A, B, C, D)):
        try:
            arrays.append(np.asarray(M, dtype=float))
        except (TypeError, ValueError):
            raise StudyError(f"{name}: {label} = {brief(M)}: expected a matrix of numbers") from None
    A, B, C, D = arrays

    def size(M):
        return {0: "a scalar", 1: f"a 1-D array of {M.size}"}.get(M.ndim, " x ".join(str(k) for k in M.shape))

    if A.ndim != 2 or A.shape[0] != A.shape[1]:
        raise StudyError(f"{name}: A is {size(A)}; expected a square matrix (n x n, n the states)")
    n = A.shape[0]
    if B.ndim != 2 or B.shape[0] != n:
        raise StudyError(f"{name}: B is {size(B)}; expected {n} rows (n x m, A is {n} x {n})")
    if C.ndim != 2 or C.shape[1] != n:
        raise StudyError(f"{name}: C is {size(C)}; expected {n} columns (p x n, A is {n} x {n})")
    if D.shape != (C.shape[0], B.shape[1]):
        raise StudyError(f"{name}: D is {size(D)}; expected {C.shape[0]} x {B.shape[1]} (p x m: C's rows by B's "
                         "columns)")
    return A, B, C, D


def same_shape(P1, P2):
    """``(A, B, C, D)`` of two plants (:func:`matrices`, named ``P1`` and ``P2``) with as many inputs and outputs.

    Raises
    ------
    StudyError
        Naming both shapes (outputs x inputs) when they differ.
    """
    M1, M2 = matrices(P1, "P1"), matrices(P2, "P2")
    if M1[3].shape != M2[3].shape:
        (p1, m1), (p2, m2) = M1[3].shape, M2[3].shape
        raise StudyError(f"P1 has {p1} output(s) and {m1} input(s), P2 has {p2} and {m2}: plants compared must have "
                         "as many outputs and as many inputs")
    return M1, M2


def proper(tf, name):
    """Refuse a transfer function (or any python-control system other than a ``StateSpace``) that is improper.

    Raises
    ------
    StudyError
        Naming ``name``, the entry and the degrees of its numerator and denominator, or a zero denominator.
    """
    for i in range(tf.noutputs):
        for j in range(tf.ninputs):
            num = np.trim_zeros(np.atleast_1d(np.asarray(tf.num[i][j], dtype=float)), "f")
            den = np.trim_zeros(np.atleast_1d(np.asarray(tf.den[i][j], dtype=float)), "f")
            if den.size == 0:
                raise StudyError(f"{name} has a zero denominator in entry ({i}, {j})")
            if num.size > den.size:
                raise StudyError(
                    f"{name} is improper: entry ({i}, {j}) has a numerator of degree {num.size - 1} over a "
                    f"denominator of degree {den.size - 1}; plants and weights must be proper")


def block_diagonal(*blocks):
    """The block-diagonal matrix of ``blocks``, the first at the top left.

    The same matrix as ``scipy.linalg.block_diag`` (a 1-D block is one row, a
    block may have no rows or no columns), without its per-call overhead, which
    dominates the small loops assembled at every sampled parameter value.

    Parameters
    ----------
    *blocks : array_like
        Matrices (any units; the result holds them unchanged).

    Returns
    -------
    ndarray
        Of shape ``(sum of rows, sum of columns)``, zero off the blocks.
    """
    blocks = [np.atleast_2d(np.asarray(b)) for b in blocks]
    out = np.zeros((sum(b.shape[0] for b in blocks), sum(b.shape[1] for b in blocks)),
                   dtype=np.result_type(*blocks) if blocks else float)
    row = col = 0
    for b in blocks:
        out[row:row + b.shape[0], col:col + b.shape[1]] = b
        row, col = row + b.shape[0], col + b.shape[1]
    return out


def series_matrices(S2, S1):
    """``(A, B, C, D)`` of the product ``S2 S1`` (``S1`` acts first), states ``[x_1; x_2]``.

    Each is affine in either factor's matrices when the other is fixed.
    """
    A1, B1, C1, D1 = S1
    A2, B2, C2, D2 = S2
    n1, n2 = A1.shape[0], A2.shape[0]
    A = np.block([[A1, np.zeros((n1, n2))], [B2 @ C1, A2]])
    return A, np.vstack([B1, B2 @ D1]), np.hstack([D2 @ C1, C2]), D2 @ D1


def norm1(A):
    """The 1-norm of a matrix (0 for an empty one)."""
    return float(np.linalg.norm(A, 1)) if A.size else 0.0


def lu_factor(A):
    """LU factors ``(lu, piv)`` of a square matrix, as :func:`scipy.linalg.lu_factor` gives them, without its warning.

    An exactly singular ``A`` shows as a zero on the diagonal of ``lu``; the
    caller's pivot or condition test judges it. (``scipy.linalg.lu_factor``
    warns then, and silencing that with :class:`warnings.catch_warnings`
    would make Python show every warning it has shown again.)

    Parameters
    ----------
    A : (n, n) array_like
        Finite (not checked).

    Returns
    -------
    lu : (n, n) ndarray
    piv : (n,) ndarray of int32
        0-based pivot indices, for :func:`scipy.linalg.lu_solve`.
    """
    import scipy.linalg

    a = np.asarray(A)
    if a.size == 0:
        return np.empty_like(a), np.arange(0, dtype=np.int32)
    getrf, = scipy.linalg.get_lapack_funcs(("getrf",), (a,))
    lu, piv, info = getrf(a)
    if info < 0:
        raise ValueError(f"LU factorisation: illegal value in argument {-info} of getrf")
    return lu, piv


def static_gain(D):
    """A continuous-time ``StateSpace`` with no states and feedthrough ``D``."""
    import control as ct

    D = np.atleast_2d(np.asarray(D, dtype=float))
    p, m = D.shape
    return ct.ss(np.zeros((0, 0)), np.zeros((0, m)), np.zeros((p, 0)), D, 0)


def as_statespace(value, name: str):
    """A continuous-time, proper ``StateSpace`` with finite matrices, from a system or a static gain.

    Raises
    ------
    StudyError
        Naming ``name``: discrete time, improper, non-finite, or not a system.
    """
    import control as ct

    if isinstance(value, ct.TransferFunction):
        if not ct.isctime(value):
            raise StudyError(f"{name} must be a continuous-time system; it has sample time {value.dt}")
        proper(value, name)
        try:
            value = ct.ss(value)
        except Exception as exc:  # pragma: no cover - python-control's own message
            raise StudyError(f"{name} cannot be realised in state space: {exc}") from exc
    elif isinstance(value, ct.StateSpace):
        if not ct.isctime(value):
            raise StudyError(f"{name} must be a continuous-time system; it has sample time {value.dt}")
    elif isinstance(value, (int, float, np.number, np.ndarray, list, tuple)):
        D = np.atleast_2d(np.asarray(value, dtype=float))
        if D.ndim != 2:
            raise StudyError(f"{name} as a static gain must be a matrix; got shape {D.shape}")
        value = static_gain(D)
    else:
        raise StudyError(f"{name} must be a python-control StateSpace or TransferFunction (or a static gain "
                         f"matrix); got {type(value).__name__}")
    A, B, C, D = matrices(value, name)
    return ct.ss(A, B, C, D, 0, inputs=list(value.input_labels), outputs=list(value.output_labels))


def evaluate(A, B, C, D, s):
    """``C (s I - A)^-1 B + D`` at one complex ``s``."""
    if A.shape[0] == 0:
        return D.astype(complex)
    return C @ np.linalg.solve(s * np.eye(A.shape[0]) - A, B) + D


def statespace(A, B, C, D, like=None, name=None, **labels):
    """``control.ss(A, B, C, D)``, with the signal names of ``like`` (a system) or ``labels``, and ``name``.

    Raises
    ------
    StudyError
        For matrices whose sizes do not fit together (:func:`check_realisation`), where python-control refuses
        them (it takes a 1-D ``B`` or ``C`` as a column or a row, and a scalar 0 for ``D``); before, its
        ``ControlDimension``.
    """
    import control as ct

    kwargs = dict(labels)
    if like is not None:
        kwargs = {"inputs": _names(like, "input_labels"), "outputs": _names(like, "output_labels")}
    if name is not None:
        kwargs["name"] = name
    try:
        return ct.ss(A, B, C, D, **kwargs)
    except ct.ControlDimension as error:
        if all(np.ndim(M) == 2 for M in (A, B, C, D)):
            check_realisation(A, B, C, D, "statespace")
        raise StudyError(f"statespace: {error}") from None


def _names(sys, attribute):
    try:
        return list(getattr(sys, attribute))
    except (AttributeError, TypeError):  # pragma: no cover - every python-control system has them
        return None


def format_eigenvalue(lam):
    """An eigenvalue as ``re+imj`` with 4 significant digits."""
    lam = complex(lam)
    return f"{lam.real:.4g}{lam.imag:+.4g}j" if lam.imag else f"{lam.real:.4g}"


def describe_mode(lam):
    """A mode in words: eigenvalue, frequency and growth rate."""
    lam = complex(lam)
    return (f"the mode at s = {format_eigenvalue(lam)} ({abs(lam.imag) / (2 * math.pi):.4g} Hz, growth rate "
            f"{lam.real:.3g} 1/s)")


def format_eigenvalues(values) -> str:
    """Comma-separated eigenvalues (or zeros) with 6 significant digits."""
    return ", ".join(f"{complex(v).real:.6g}{complex(v).imag:+.6g}j" if complex(v).imag else f"{complex(v).real:.6g}"
                     for v in values)




def smallest_eigenpairs(A, k):
    """The ``k`` eigenvalues of smallest magnitude of a real square ``A`` and their eigenvectors, or None.

    Shift-invert Arnoldi about zero (ARPACK through ``scipy.sparse.linalg.eigs``,
    one LU factorisation of ``A``, a fixed start vector, tolerance at rounding):
    for a few eigenpairs of a matrix of some hundreds of states, several times
    cheaper than its dense eigendecomposition. None where ``A`` is (nearly)
    singular, ``k`` is not well below its order, or ARPACK does not converge.
    Returns ``(eigenvalues, vectors)`` in ARPACK's order.
    """
    import scipy.linalg
    import scipy.sparse.linalg

    A = np.asarray(A, dtype=float)
    N = A.shape[0]
    if k < 1 or k >= N - 2:
        return None
    lu, piv = lu_factor(A)
    pivots = np.abs(np.diag(lu))
    if not (np.all(np.isfinite(pivots)) and pivots.min() > 1e-13 * pivots.max()):
        return None
    operator = scipy.sparse.linalg.LinearOperator(
        (N, N), matvec=lambda x: scipy.linalg.lu_solve((lu, piv), np.asarray(x).ravel(), check_finite=False),
        dtype=float)
    try:
        inverse, X = scipy.sparse.linalg.eigs(operator, k=k, which="LM", tol=0.0, v0=np.ones(N),
                                              ncv=min(N - 1, 2 * k + 1))
    except (scipy.sparse.linalg.ArpackError, scipy.sparse.linalg.ArpackNoConvergence, ValueError):
        return None
    if not (np.all(np.isfinite(inverse)) and np.all(inverse != 0)):
        return None
    return 1.0 / inverse, X
