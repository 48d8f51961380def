"""System norms: the H-infinity norm (certified) and the H2 norm.

* :func:`hinf_norm` -- the H-infinity norm of a stable system and the
  frequency of its peak: where the eigenvectors are well conditioned, a modal
  sweep refined around its peaks, certified by one Hamiltonian eigenvalue
  test; otherwise (or if that test finds a higher peak) a Hamiltonian
  iteration of the Boyd-Balakrishnan / Bruinsma-Steinbuch kind on a
  state-scaled realization, checked against a frequency sweep and against
  SLICOT's ``AB13DD`` (through ``control.linfnorm``); every value is confirmed
  by evaluating the frequency response where it is attained.
* :func:`h2_norm` -- the H2 norm from both gramians of a balanced realisation.
* :func:`lyapunov_factor` -- a square-root factor ``L L^T`` of a gramian
  (Hammarling's method, SLICOT ``SB03OD``), positive semidefinite by construction;
  :func:`hankel_singular_values_matrices` -- the singular values of ``Lo^T Lc``.
* :func:`schur_lyapunov`, :func:`schur_sylvester` -- Lyapunov and Sylvester
  equations in real Schur coordinates, blocked (recursive splitting, matrix
  products between LAPACK ``TRSYL`` calls on small diagonal blocks);
  :class:`ContinuousLyapunov` -- one Schur form for many right-hand sides;
  :class:`ModalLyapunov` -- the same equation in the real modal coordinates of
  ``A``, solved elementwise (``O(n^2)`` a right-hand side).

Frequencies are in rad/s.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import scipy.linalg
import scipy.optimize

from ..bounds import check_flag, check_number
from ..errors import NumericalError, SawbladeWarning, StudyError, warn
from .frequency import MODAL_CONDITION, ModalResponse, SchurResponse, maximise, sweep_grid
from .scaling import balance, modal_balanced, real_modal_transform
from .stability import is_stable
from .statespace import matrices, norm1

__all__ = ["hinf_norm", "hinf_norm_matrices", "h2_norm", "imaginary_crossings", "psd_factor", "lyapunov_factor",
           "hankel_singular_values_matrices", "ContinuousLyapunov", "ModalLyapunov", "schur_lyapunov",
           "schur_sylvester", "SCHUR_BLOCK"]


def imaginary_crossings(A, B, C, D, gamma):
    """Frequencies ``omega >= 0`` at which ``gamma`` is a singular value of ``G(j omega)``.

    They are the imaginary-axis eigenvalues ``j omega`` of the Hamiltonian (``gamma``
    above the largest singular value of ``D``)

        H = [[A - B R^-1 D^T C,    -gamma B R^-1 B^T      ],
             [gamma C^T S^-1 C,    -A^T + C^T D R^-1 B^T  ]],
        R = D^T D - gamma^2 I,  S = D D^T - gamma^2 I.
    """
    m, p = B.shape[1], C.shape[0]
    R = D.T @ D - gamma ** 2 * np.eye(m)
    S = D @ D.T - gamma ** 2 * np.eye(p)
    RiDtC = np.linalg.solve(R, D.T @ C)
    RiBt = np.linalg.solve(R, B.T)
    H = np.block([[A - B @ RiDtC, -gamma * B @ RiBt],
                  [gamma * C.T @ np.linalg.solve(S, C), -A.T + (C.T @ D) @ RiBt]])
    ev = scipy.linalg.eigvals(H)
    ev = ev[np.isfinite(ev)]
    on_axis = np.abs(ev.real) <= 1e-6 * np.abs(ev) + 1e-11 * max(norm1(H), 1e-300)
    w = np.sort(np.abs(ev[on_axis & (ev.imag >= 0)].imag))
    if w.size > 1:  # merge duplicates
        keep = np.concatenate([[True], np.diff(w) > 1e-12 * np.maximum(w[1:], 1e-300)])
        w = w[keep]
    return w


def _hinf_hamiltonian(real, gamma_lb, w_lb, tol, max_iter=60):
    """Bruinsma-Steinbuch iteration from a lower bound; returns ``(lower, omega, upper)``."""
    A, B, C, D = real.A, real.B, real.C, real.D
    for _ in range(max_iter):
        gamma = (1.0 + 2.0 * tol) * gamma_lb
        w = imaginary_crossings(A, B, C, D, gamma)
        if w.size == 0:
            return gamma_lb, w_lb, gamma
        mids = [w]
        if w.size > 1:
            lo, hi = w[:-1], w[1:]
            mids.append(0.5 * (lo + hi))
            pos = lo > 0
            mids.append(np.sqrt(lo[pos] * hi[pos]))
        mids = np.concatenate(mids)
        s = real.sigma_max(mids)
        k = int(np.argmax(s))
        if s[k] <= gamma:
            # the candidate eigenvalues were not genuine crossings of a peak above gamma
            return gamma_lb, w_lb, gamma
        gamma_lb, w_lb = float(s[k]), float(mids[k])
    warn("the Hamiltonian iteration for the H-infinity norm did not converge; using its lower bound",
         SawbladeWarning, stacklevel=3)
    return gamma_lb, w_lb, math.inf


def _hinf_modal(A, B, C, D, tol, eigenvectors=None, condition=MODAL_CONDITION):
    """The fast route of :func:`hinf_norm_matrices`: a modal sweep certified by one Hamiltonian test.

    Returns None where it does not apply (no states, eigenvectors ill conditioned,
    not stable), else ``(certified, value, omega)``: with ``certified`` the norm
    and its frequency; otherwise ``sigma_max(G(j omega)) = value`` (confirmed by
    an LU solve) is a lower bound for the full route to start from.
    """
    if A.shape[0] == 0:
        return None
    if eigenvectors is None:
        A, B, C = balance(A, B, C)
        modal = ModalResponse.of(A, B, C, D, condition)
    else:   # the given eigenvectors in the state-scaled coordinates, unit columns (as a dense solver's)
        A, B, C, t = balance(A, B, C, scaling=True)
        lam, V = eigenvectors
        V = V / t[:, None]
        modal = ModalResponse.from_eigen(A, B, C, D, lam, V / np.linalg.norm(V, axis=0)[None, :], condition)
    if modal is None or not is_stable(modal.poles, norm1(A)):
        return None
    d_norm = float(np.linalg.norm(D, 2)) if D.size else 0.0
    value, omega = maximise(modal.sigma_max, sweep_grid(modal.poles), jump=0.05)
    confirmed = float(modal.confirm([omega])[0])
    if not abs(confirmed - value) <= 1e-6 * value:  # the modal sum is not accurate here
        return None
    peak_error, value = abs(confirmed - value), confirmed
    if d_norm >= value:
        value, omega = d_norm, math.inf
    if not value > 0:
        return None
    # gamma = (1 + 2 tol) value is an upper bound iff no singular value of G reaches it: no
    # imaginary-axis eigenvalue of the Hamiltonian, or none that bounds an interval above gamma
    gamma = 1.0 + 2.0 * tol
    w = imaginary_crossings(A, B, C / value, D / value, gamma)
    if w.size:
        mids = [w]
        if w.size > 1:
            lo, hi = w[:-1], w[1:]
            mids += [0.5 * (lo + hi), np.sqrt(lo[lo > 0] * hi[lo > 0])]
        mids = np.concatenate(mids)
        # screened by the modal sum (a wide margin for its rounding), confirmed by LU solves
        at_mids = modal.sigma_max(mids)
        near = mids[at_mids > (1.0 - 1e-3) * gamma * value]
        if near.size > 32:
            near = _flat_screen(modal, mids, at_mids, near, value, gamma, peak_error)
            if near is None:
                return False, value, omega
        if near.size:
            s = modal.confirm(near)
            k = int(np.argmax(s))
            if s[k] > gamma * value:  # a genuine crossing: the sweep missed a higher peak
                return False, float(s[k]), float(near[k])
    return True, value, omega


def _flat_screen(modal, mids, at_mids, near, value, gamma, peak_error):
    """The frequencies among ``mids`` at which the singular value may exceed ``gamma value``, or None
    if that cannot be told cheaply.

    ``near`` holds more of them than are worth confirming one by one, all within the modal
    screen's wide margin of the peak: a response flat to within it (an all-pass error system,
    where every lightly damped pole and its mirror image count as crossings) would otherwise
    go to the full route. The modal sum's own error is measured instead, by LU solves at four
    of these frequencies (and ``peak_error`` at the peak); where a hundred times the largest
    is below half the certificate's margin ``(gamma - 1) value``, the modal values screen
    ``mids`` with that hundredfold error as their margin.
    """
    sample = np.unique(near[np.linspace(0, near.size - 1, 4).round().astype(int)])
    error = max(float(np.max(np.abs(modal.confirm(sample) - modal.sigma_max(sample)))), peak_error)
    if not 100.0 * error <= 0.5 * (gamma - 1.0) * value:
        return None
    near = mids[at_mids > gamma * value - 100.0 * error]
    return near if near.size <= 32 else None


def hinf_norm_matrices(A, B, C, D, tol=1e-8, method="auto", eigenvectors=None, condition=MODAL_CONDITION):
    """H-infinity norm of ``(A, B, C, D)``; ``(inf, omega)`` if unstable. See :func:`hinf_norm`.

    ``method``: ``"auto"`` (the modal route where it is certified, else the full route),
    ``"full"`` (the full route alone) or ``"modal"`` (the modal route alone: NumericalError
    where it does not apply or is not certified, an unstable system included).

    ``eigenvectors``: ``(lam, V)`` with ``A V = V diag(lam)`` already known (a structured
    eigensolver's, certified by its residuals): the modal route sweeps with them instead of
    a dense eigendecomposition of ``A``. What certifies the norm is unchanged: the LU
    solves and the Hamiltonian test on ``(A, B, C, D)`` itself.

    ``condition``: the largest condition number of the (state-scaled, unit) eigenvectors
    for which the modal route sweeps (LAPACK's 1-norm estimate). The modal sums lose about
    ``log10(condition)`` digits, which only the sweep's search sees: the value returned is
    confirmed by an LU solve, and a sweep that missed a higher peak is caught by the
    Hamiltonian test, as ever.
    """
    if method not in ("auto", "full", "modal"):
        raise StudyError(f"hinf_norm: method = {method!r}; allowed: 'auto', 'full', 'modal'")
    fast = _hinf_modal(A, B, C, D, tol, eigenvectors, condition) if method != "full" else None
    if fast is not None and fast[0]:
        return fast[1], fast[2]
    if method == "modal":
        raise NumericalError("H-infinity norm: the modal route does not apply or was not certified")
    return _hinf_schur(A, B, C, D, tol, start=None if fast is None else fast[1:])


def _hinf_schur(A, B, C, D, tol=1e-8, start=None):
    """The full route of :func:`hinf_norm_matrices`: Hamiltonian iteration, Schur-form sweep and AB13DD.

    ``start``, a confirmed ``(sigma_max(G(j omega)), omega)``, is where the
    Hamiltonian iteration starts if it exceeds the first lower bound.
    """
    import control as ct

    real = SchurResponse(A, B, C, D)
    d_norm = float(np.linalg.norm(real.D, 2)) if real.D.size else 0.0
    if real.n == 0:
        return d_norm, 0.0
    poles = real.poles
    if not is_stable(poles, real.scale):
        k = int(np.argmax(poles.real))
        return math.inf, float(abs(poles[k].imag))

    # lower bound: omega = 0, infinity and the poles' frequencies
    w0 = np.unique(np.concatenate([[0.0], np.abs(poles), np.abs(poles.imag)]))
    s0 = real.sigma_max(w0)
    k = int(np.argmax(s0))
    gamma0, wgamma0 = float(s0[k]), float(w0[k])
    if d_norm >= gamma0:
        gamma0, wgamma0 = d_norm, math.inf
    if start is not None and start[0] > gamma0:
        gamma0, wgamma0 = float(start[0]), float(start[1])
    scale = gamma0 if gamma0 > 0 else 1.0
    scaled = SchurResponse(A, B, C / scale, D / scale)  # gains of order one, state scaling redone
    candidates = [(gamma0 / scale, wgamma0)]  # (value, omega): confirmed sigma_max(G(j omega)), scaled

    # 1. Hamiltonian iteration
    if gamma0 > 0:
        h_lb, h_w, h_ub = _hinf_hamiltonian(scaled, 1.0, wgamma0, tol)
        candidates.append((h_lb, h_w))
    else:
        h_ub = math.inf

    # 2. sweep, refined around its peaks
    grid = sweep_grid(poles)
    sweep_value, sweep_w = maximise(scaled.sigma_max, grid, jump=0.05)
    candidates.append((sweep_value, sweep_w))

    # 3. SLICOT AB13DD through python-control, confirmed by the frequency response
    try:
        peak, fpeak = ct.linfnorm(ct.ss(scaled.A, scaled.B, scaled.C, scaled.D), tol=min(1e-10, tol))
        fpeak = float(fpeak)
        if np.isfinite(peak):
            check = float(scaled.sigma_max([fpeak])[0]) if np.isfinite(fpeak) else d_norm / scale
            candidates.append((check, fpeak))
    except Exception:  # slycot missing or AB13DD failure: the two routes above remain
        pass

    # polish the best one locally
    value, omega = max(candidates, key=lambda c: c[0])
    if np.isfinite(omega) and omega > 0:
        a, b = omega * (1 - 1e-3), omega * (1 + 1e-3)
        res = scipy.optimize.minimize_scalar(lambda x: -float(scaled.sigma_max([x])[0]), bounds=(a, b),
                                             method="bounded", options={"xatol": 1e-12 * b})
        if -res.fun > value:
            value, omega = float(-res.fun), float(res.x)
    if value > h_ub * (1.0 + 1e-6):
        warn(f"H-infinity norm: the frequency response reaches {value * scale:.9g} at {omega:.6g} rad/s, "
             f"above the Hamiltonian bound {h_ub * scale:.9g}; using the larger value",
             SawbladeWarning, stacklevel=3)
    return value * scale, omega


def hinf_norm(sys, tol=1e-8):
    """H-infinity norm of a stable continuous-time system and the frequency of its peak.

    Parameters
    ----------
    sys : control.StateSpace or control.TransferFunction
        Continuous-time system, SISO or MIMO.
    tol : float
        Relative accuracy of the Hamiltonian iteration, in ``(0, 0.1)``: the true
        norm is at most ``(1 + 2 tol)`` times the value returned (barring a peak
        the iteration and both cross-checks miss).

    Returns
    -------
    norm : float
        ``sup_omega sigma_max(G(j omega))``; ``inf`` if ``sys`` has a pole in the
        closed right half plane (the imaginary axis included, within a relative
        1e-9 of the pole's magnitude).
    omega : float
        Frequency [rad/s] of the peak (``inf`` for a peak at infinite frequency,
        0 for a static gain); for an unstable system, ``|Im|`` of its rightmost pole.

    Notes
    -----
    ``gamma`` is a singular value of ``G(j omega)`` iff ``j omega`` is an
    eigenvalue of the Hamiltonian

        H(gamma) = [[A - B R^-1 D^T C, -gamma B R^-1 B^T], [gamma C^T S^-1 C, -A^T + C^T D R^-1 B^T]],

    ``R = D^T D - gamma^2 I``, ``S = D D^T - gamma^2 I`` (Boyd, Balakrishnan & Kabamba
    1989), on a state-scaled realization (a diagonal similarity) with the output
    normalised by a lower bound.

    *Fast route* (stable systems whose eigenvector matrix ``V`` has a condition
    number below 1e6, e.g. lightly damped structures): ``G(j omega) = D + C V
    (j omega I - Lambda)^-1 V^-1 B`` is swept through every pole's frequency
    (with points either side of lightly damped poles), refined where it changes
    fast and polished around its highest peaks; the peak is re-evaluated by an
    LU solve of ``(j omega I - A) X = B``, and this confirmed value ``g`` is
    certified by one eigenvalue problem: if ``H((1 + 2 tol) g)`` has no
    imaginary-axis eigenvalue, or none bounding an interval on which a singular
    value exceeds ``(1 + 2 tol) g`` (checked at the crossings and between them, as
    in the iteration below), ``g`` is returned. A sweep that missed a higher peak
    hands the higher value it found there to the full route.

    *Full route*: the lower bound is the largest singular value at 0, at
    infinity and at the poles' frequencies (or the fast route's). The iteration
    of Bruinsma & Steinbuch (1990) tests ``gamma = (1 + 2 tol)`` times the lower
    bound; if ``H`` has imaginary-axis eigenvalues, the largest singular value at
    the midpoints between them is the new lower bound, else ``gamma`` is an upper
    bound. Independently, a sweep (frequency responses from a complex Schur form
    of ``A``) refined around its peaks and SLICOT's AB13DD (``control.linfnorm``)
    give more candidates; each is confirmed by evaluating the frequency response
    at its frequency, and the largest is returned. A warning
    (:class:`sawblade.SawbladeWarning`) says so if it exceeds the Hamiltonian
    upper bound.

    References: S. Boyd, V. Balakrishnan, P. Kabamba, Math. Control Signals Systems
    2 (1989) 207-219; N. A. Bruinsma, M. Steinbuch, Systems Control Lett. 14 (1990)
    287-293.

    Examples
    --------
    >>> import control as ct
    >>> from sawblade.lti import hinf_norm
    >>> zeta, wn = 1e-3, 1e3
    >>> norm, omega = hinf_norm(ct.tf([wn**2], [1, 2 * zeta * wn, wn**2]))
    >>> round(norm, 3), round(omega, 3)
    (500.0, 999.999)
    """
    tol = check_number("tol", tol, 0.0, 0.1, low_open=True, high_open=True)
    return hinf_norm_matrices(*matrices(sys), tol=tol)


def h2_norm(sys, modal=True):
    """H2 norm of a continuous-time system.

    Parameters
    ----------
    sys : control.StateSpace or control.TransferFunction
    modal : bool
        Solve on the real modal form where the eigenvectors are conditioned
        better than 1e7 (:func:`sawblade.lti.scaling.modal_balanced`); False:
        on the TB01ID-balanced states as given, for a system whose modal
        gramian was refused (near a defective eigenvalue the modal transform
        loses digits the Lyapunov solve keeps).

    Returns
    -------
    float
        ``sqrt(trace(C W_c C^T))`` with ``A W_c + W_c A^T + B B^T = 0``; ``inf``
        for an unstable system or a non-zero feedthrough ``D``.

    Notes
    -----
    The Lyapunov equation is solved on a balanced (TB01ID) realisation; the
    observability-gramian route ``sqrt(trace(B^T W_o B))`` is computed too. If
    the two differ by more than 1e-6 (relative) on the modal form, both are
    solved again on the balanced states as given (near a double pole the modal
    transform loses the digits: 1e-4 of the norm at a gap of 1e-12, where the
    states as given keep 1e-16); if they still differ, a
    :class:`SawbladeWarning` says so and the larger is returned.
    """
    modal = check_flag("modal", modal)
    A, B, C, D = matrices(sys)
    if A.shape[0] == 0:
        return 0.0 if not np.any(D) else math.inf
    if np.any(D != 0.0):
        return math.inf
    poles = np.linalg.eigvals(A)
    if not is_stable(poles):
        return math.inf
    first, second = _gramian_traces(*(modal_balanced(A, B, C)[:3] if modal else balance(A, B, C, method="tb01id")))
    if modal and not _traces_agree(first, second):
        first, second = _gramian_traces(*balance(A, B, C, method="tb01id"))
    if not _traces_agree(first, second):
        warn(f"H2 norm: the controllability and observability gramians disagree "
             f"({math.sqrt(max(first, 0)):.6g} vs {math.sqrt(max(second, 0)):.6g}); the larger is returned",
             SawbladeWarning, stacklevel=2)
        return math.sqrt(max(first, second, 0.0))
    return math.sqrt(max(0.5 * (first + second), 0.0))


def _gramian_traces(A, B, C):
    """``(trace(C W_c C^T), trace(B^T W_o B))``: the squared H2 norm from each gramian."""
    Wc = scipy.linalg.solve_continuous_lyapunov(A, -B @ B.T)
    Wo = scipy.linalg.solve_continuous_lyapunov(A.T, -C.T @ C)
    return float(np.trace(C @ Wc @ C.T)), float(np.trace(B.T @ Wo @ B))


def _traces_agree(first, second):
    """The two squared norms of :func:`_gramian_traces` within 1e-6 of each other (relative)."""
    return abs(first - second) <= 1e-6 * max(abs(first), abs(second), np.finfo(float).tiny)


def psd_factor(X):
    """``L`` with ``L L^T = X`` for a symmetric positive semidefinite ``X`` (negative rounding clipped)."""
    X = 0.5 * (X + X.T)
    w, U = np.linalg.eigh(X)
    return U * np.sqrt(np.clip(w, 0.0, None))


def _hammarling(A, B):
    """Hammarling's Cholesky factor of the solution of ``A X + X A^T + B B^T = 0`` (SLICOT SB03OD)."""
    from slycot import sb03od

    n, m = B.shape
    Bw = np.zeros((n, max(n, m)))
    Bw[:, :m] = B
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # SB03OD warns for a (nearly) singular equation: not trusted then
        U, scale, _ = sb03od(n, m, np.array(A, dtype=float, order="F"), np.zeros((n, n)), Bw, "C", "N", "T")
    if not (scale > 0 and np.all(np.isfinite(U))):
        raise ArithmeticError("SB03OD: no finite factor")
    return np.triu(U) / scale


def lyapunov_factor(A, B, method="hammarling"):
    """A factor ``L`` with ``L L^T = X``, ``A X + X A^T + B B^T = 0``, for a stable ``A``.

    ``X`` is the controllability gramian of ``(A, B)``; the observability
    gramian of ``(A, C)`` is ``lyapunov_factor(A.T, C.T)``.

    Parameters
    ----------
    A : (n, n) ndarray
        Stable (every eigenvalue in the open left half plane; not checked here).
    B : (n, m) ndarray
    method : {"hammarling", "eigen"}
        ``"hammarling"``: the Cholesky factor computed directly, without forming
        ``X`` (SLICOT ``SB03OD``), so that it is positive semidefinite by
        construction and small singular values keep their relative accuracy;
        falls back to ``"eigen"`` where SLICOT is missing or reports a nearly
        singular equation. ``"eigen"``: ``X`` by Bartels-Stewart
        (:func:`scipy.linalg.solve_continuous_lyapunov`) and
        :func:`psd_factor` (negative eigenvalues from rounding clipped to zero).

    Returns
    -------
    (n, n) ndarray
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    if method not in ("hammarling", "eigen"):
        raise StudyError(f"method = {method!r}: must be 'hammarling' or 'eigen'")
    n = A.shape[0]
    if n == 0:
        return np.zeros((0, 0))
    if B.shape[1] == 0 or not np.any(B):
        return np.zeros((n, n))
    if method == "hammarling":
        try:
            return _hammarling(A, B)
        except (ImportError, ArithmeticError, ValueError, RuntimeError, Warning):  # SLICOT's errors and warnings
            pass
    X = scipy.linalg.solve_continuous_lyapunov(A, -B @ B.T)
    return psd_factor(X)


def hankel_singular_values_matrices(A, B, C, method="hammarling"):
    """Hankel singular values of a stable ``(A, B, C)``, descending, never NaN.

    They are the square roots of the eigenvalues of ``P Q`` (``P``, ``Q`` the
    controllability and observability gramians), computed without forming that
    product as the singular values of ``Lo^T Lc`` with ``P = Lc Lc^T``,
    ``Q = Lo Lo^T`` from :func:`lyapunov_factor` (``method``). They are
    non-negative by construction (an exactly uncontrollable or unobservable
    state gives a value at rounding level, not a NaN), accurate to about
    ``eps`` times the largest, and sorted in descending order.
    """
    A = np.asarray(A, dtype=float)
    if A.shape[0] == 0:
        return np.zeros(0)
    Lc = lyapunov_factor(A, B, method)
    Lo = lyapunov_factor(A.T, np.asarray(C, dtype=float).T, method)
    return np.linalg.svd(Lo.T @ Lc, compute_uv=False)


#: diagonal blocks up to this order are solved by one LAPACK ``TRSYL`` call (:func:`schur_sylvester`)
SCHUR_BLOCK = 48


def _trsyl(S, T, C):
    """``X`` with ``S X + X T^T = C`` by LAPACK ``TRSYL`` (``S``, ``T`` upper quasi-triangular)."""
    X, scale, info = _DTRSYL(S, T, C, tranb="T")
    if info < 0:
        raise ValueError(f"TRSYL: illegal value in argument {-info}")
    if info == 1:
        warn("schur_sylvester: S and -T have (nearly) common eigenvalues; the solution was obtained by "
             "perturbing them", RuntimeWarning, stacklevel=3)
    return X / scale if scale != 1.0 else X


_DTRSYL = scipy.linalg.lapack.dtrsyl


def _halve(T):
    """Where to split an upper quasi-triangular ``T`` in two: near the middle, never inside a 2 x 2 block."""
    k = T.shape[0] // 2
    return k + 1 if T[k, k - 1] != 0.0 else k


def _sylvester_into(S, T, C, X):
    """:func:`schur_sylvester` written into ``X`` (``C`` is overwritten)."""
    m, n = C.shape
    if m <= SCHUR_BLOCK and n <= SCHUR_BLOCK:
        X[...] = _trsyl(S, T, C)
    elif m >= n:   # S = [[S11, S12], [0, S22]]: the lower rows first
        k = _halve(S)
        _sylvester_into(S[k:, k:], T, C[k:], X[k:])
        C[:k] -= S[:k, k:] @ X[k:]
        _sylvester_into(S[:k, :k], T, C[:k], X[:k])
    else:          # T^T = [[T11^T, 0], [T12^T, T22^T]]: the right columns first
        k = _halve(T)
        _sylvester_into(S, T[k:, k:], C[:, k:], X[:, k:])
        C[:, :k] -= X[:, k:] @ T[:k, k:].T
        _sylvester_into(S, T[:k, :k], C[:, :k], X[:, :k])


def schur_sylvester(S, T, C):
    """``X`` with ``S X + X T^T = C``, ``S`` and ``T`` upper quasi-triangular (real Schur forms).

    Parameters
    ----------
    S : ndarray, shape (m, m)
    T : ndarray, shape (n, n)
        Real Schur forms (1 x 1 and 2 x 2 diagonal blocks), with no eigenvalue
        of ``S`` the negative of one of ``T``.
    C : ndarray, shape (m, n)

    Returns
    -------
    ndarray, shape (m, n)

    Notes
    -----
    The larger side is split in two at a block boundary, the block that
    does not depend on the other solved first and its contribution removed
    from the other's right-hand side by one matrix product; blocks of order
    :data:`SCHUR_BLOCK` or less go to LAPACK ``TRSYL`` (Jonsson and
    Kagstrom, "Recursive blocked algorithms for solving triangular
    systems", ACM TOMS 28, 2002). The same equations as one ``TRSYL`` call on
    the whole, solved in another order: equal to rounding, and several times
    faster from order ~100 on, where most of the work becomes matrix products.
    """
    S, T = np.asarray(S, dtype=float), np.asarray(T, dtype=float)
    C = np.array(C, dtype=float)
    X = np.empty_like(C)
    _sylvester_into(S, T, C, X)
    return X


def _lyapunov_into(T, Q, X):
    """:func:`schur_lyapunov` written into ``X`` (``Q`` is overwritten)."""
    n = T.shape[0]
    if n <= SCHUR_BLOCK:
        X[...] = _trsyl(T, T, Q)
        return
    k = _halve(T)
    T12 = T[:k, k:]
    _lyapunov_into(T[k:, k:], Q[k:, k:], X[k:, k:])
    Q[:k, k:] -= T12 @ X[k:, k:]
    _sylvester_into(T[:k, :k], T[k:, k:], Q[:k, k:], X[:k, k:])
    X[k:, :k] = X[:k, k:].T
    W = T12 @ X[k:, :k]
    Q[:k, :k] -= W
    Q[:k, :k] -= W.T
    _lyapunov_into(T[:k, :k], Q[:k, :k], X[:k, :k])


def schur_lyapunov(T, Q):
    """``X`` with ``T X + X T^T = Q`` for an upper quasi-triangular ``T`` and a symmetric ``Q``.

    Parameters
    ----------
    T : ndarray, shape (n, n)
        A real Schur form with no two eigenvalues summing to zero.
    Q : ndarray, shape (n, n)
        Symmetric.

    Returns
    -------
    ndarray, shape (n, n)
        The solution (symmetric but for the diagonal blocks of order
        :data:`SCHUR_BLOCK` or less, solved whole, which are so to rounding).

    Notes
    -----
    With ``T = [[T11, T12], [0, T22]]`` the blocks of ``X`` follow one after
    another: ``X22`` from the Lyapunov equation of ``T22``, ``X12`` from the
    Sylvester equation ``T11 X12 + X12 T22^T = Q12 - T12 X22``
    (:func:`schur_sylvester`), and ``X11`` from the Lyapunov equation of
    ``T11`` with ``Q11 - T12 X12^T - X12 T12^T``: the symmetry is used, so
    only one off-diagonal block is solved for.
    """
    T = np.asarray(T, dtype=float)
    Q = np.array(Q, dtype=float)
    X = np.empty_like(Q)
    _lyapunov_into(T, Q, X)
    return X


class ContinuousLyapunov:
    """``A X + X A^T = Q`` for one ``A`` and many ``Q``: the real Schur form of ``A`` computed once.

    Parameters
    ----------
    A : ndarray, shape (n, n)
    method : {"trsyl", "blocked"}
        ``"trsyl"``: :meth:`solve` does what ``scipy.linalg.solve_continuous_lyapunov(A, Q)``
        does (the same Schur form, products and LAPACK TRSYL call, so the same
        numbers) without repeating the Schur decomposition for every right-hand
        side. ``"blocked"``: the same equation by :func:`schur_lyapunov` (equal
        to rounding; several times faster from order ~100 on), for symmetric ``Q``.
    schur : tuple, optional
        ``(T, U)``, a real Schur form of ``A`` (``A = U T U^T``, ``T`` upper
        quasi-triangular in standard form) already at hand: used instead of
        decomposing ``A`` again.
    """

    def __init__(self, A, method="trsyl", schur=None):
        if method not in ("trsyl", "blocked"):
            raise StudyError(f"method = {method!r}: use 'trsyl' or 'blocked'")
        self.A = np.atleast_2d(np.asarray(A, dtype=float))
        self.method = method
        self._r, self._u = scipy.linalg.schur(self.A, output="real") if schur is None else schur
        self._trsyl = scipy.linalg.get_lapack_funcs("trsyl", (self._r, self._r))

    @property
    def schur(self):
        """``(T, U)``: the real Schur form the equations are solved in (``A = U T U^T``)."""
        return self._r, self._u

    def solve(self, Q):
        """``X`` with ``A X + X A^T = Q`` (real ``Q``; symmetric for ``method = "blocked"``)."""
        q = np.atleast_2d(np.asarray(Q, dtype=float))
        u = self._u
        f = u.conj().T.dot(q.dot(u))
        if self.method == "blocked":
            return u.dot(schur_lyapunov(self._r, f)).dot(u.conj().T)
        y, scale, info = self._trsyl(self._r, self._r, f, tranb="T")
        if info < 0:
            raise ValueError(f"TRSYL: illegal value in argument {-info}")
        if info == 1:
            warn("Input \"a\" has an eigenvalue pair whose sum is very close to or exactly zero. The "
                 "solution is obtained via perturbing the coefficients.", RuntimeWarning, stacklevel=2)
        y *= scale
        return u.dot(y).dot(u.conj().T)


class ModalLyapunov:
    """``A X + X A^T = Q`` for one diagonalisable ``A`` and many symmetric ``Q``, in its real modal coordinates.

    With ``A T = T L`` (``T`` the real modal transform of
    :func:`sawblade.lti.scaling.real_modal_transform`, its columns reordered
    as ``[x | y | r]``: the real and imaginary parts of the eigenvectors of
    the ``m`` pairs ``sigma + i omega``, ``omega > 0``, then the ``k`` real
    ones), ``X = T Xm T^T`` and ``Q = T Qm T^T`` turn the equation into
    ``L Xm + Xm L^T = Qm``, which decouples entry by entry in the complex
    eigenvector coordinates: :meth:`solve_modal` is ``O(n^2)`` arithmetic
    on four blocks, against the ``O(n^3)`` of a Schur-form solve.

    Parameters
    ----------
    A : ndarray, shape (n, n)
        Real; no eigenvalue the negative of another (``A (+) A`` regular).
    limit : float
        Largest accepted condition number of ``T``; above it, where ``A`` is
        defective, or where two eigenvalues sum to exactly 0, :attr:`transform`
        is None and the Schur route (:func:`schur_lyapunov`) is the one to use.

    Attributes
    ----------
    transform : ndarray or None
        ``T``, columns ``[x | y | r]``.
    eigenvalues : ndarray
        ``sigma + i omega`` of the pairs, then the real ones (complex; each pair once).

    Notes
    -----
    In the coordinates ``v = x + i y``, ``v-bar``, ``r`` the solution is
    ``W_jl = Q_jl / (lambda_j + lambda_l)``. For the blocks ``X11, X12, X21,
    X22`` (pairs by pairs, ``x`` and ``y`` parts), ``X13, X23`` (pairs by
    reals) and ``X33`` this reads ``Z1 = (X11 - X22) - i (X12 + X21)``
    divided by ``lambda_j + lambda_l``, ``Z2 = (X11 + X22) + i (X12 - X21)``
    by ``lambda_j + conj(lambda_l)``, ``Z3 = X13 - i X23`` by ``lambda_j +
    r_l`` and ``X33`` by ``r_j + r_l``. The backward error is at rounding
    level where ``T`` is well conditioned (``tests/test_perf_routes.py``
    checks it against :func:`scipy.linalg.solve_continuous_lyapunov`).
    """

    def __init__(self, A, limit=1e6):
        A = np.asarray(A, dtype=float)
        self.transform, self.eigenvalues = None, np.zeros(0, dtype=complex)
        form = real_modal_transform(A, limit)
        if form is None:
            return
        T, blocks = form
        pairs = np.array([first for first, size in blocks if size == 2], dtype=int)
        reals = np.array([first for first, size in blocks if size == 1], dtype=int)
        self.transform = T = np.ascontiguousarray(T[:, np.concatenate([pairs, pairs + 1, reals])])
        m = pairs.size
        L = np.linalg.solve(T, A @ T)
        lam = L.diagonal()[:m] + 1j * L.diagonal(m)[:m]
        r = L.diagonal()[2 * m:]
        self.eigenvalues = np.concatenate([lam, r.astype(complex)])
        self._m = m
        with np.errstate(divide="ignore", invalid="ignore"):
            self._pair_pair = 1.0 / (lam[:, None] + lam[None, :])
            self._pair_conj = 1.0 / (lam[:, None] + lam.conj()[None, :])
            self._pair_real = 1.0 / (lam[:, None] + r[None, :])
            self._real_real = 1.0 / (r[:, None] + r[None, :])
        if not all(np.all(np.isfinite(D)) for D in (self._pair_pair, self._pair_conj, self._pair_real,
                                                     self._real_real)):
            self.transform = None          # A (+) A singular: no unique solution

    def solve_modal(self, Q):
        """``Xm`` with ``L Xm + Xm L^T = Qm``: a symmetric ``Qm`` in the modal coordinates, ``Xm`` symmetric."""
        m = self._m
        x, y, r = slice(0, m), slice(m, 2 * m), slice(2 * m, None)
        Q11, Q12, Q22 = Q[x, x], Q[x, y], Q[y, y]
        Q21 = Q[y, x]
        z1 = ((Q11 - Q22) - 1j * (Q12 + Q21)) * self._pair_pair
        z2 = ((Q11 + Q22) + 1j * (Q12 - Q21)) * self._pair_conj
        z3 = (Q[x, r] - 1j * Q[y, r]) * self._pair_real
        X = np.empty(Q.shape)
        X[x, x] = 0.5 * (z1.real + z2.real)
        X[y, y] = 0.5 * (z2.real - z1.real)
        X[x, y] = 0.5 * (z2.imag - z1.imag)
        X[y, x] = -0.5 * (z1.imag + z2.imag)
        X[x, r] = z3.real
        X[y, r] = -z3.imag
        X[r, :2 * m] = X[:2 * m, r].T
        X[r, r] = Q[r, r] * self._real_real
        return X

    def solve(self, Q):
        """``X`` with ``A X + X A^T = Q`` (symmetric ``Q``), through :meth:`solve_modal`."""
        T = self.transform
        Qm = np.linalg.solve(T, np.linalg.solve(T, np.asarray(Q, dtype=float)).T)
        return T @ self.solve_modal(0.5 * (Qm + Qm.T)) @ T.T
