"""The gap metric ``delta_g(P1, P2)`` (Georgiou) and the directed gap.

:func:`directed_gap` is ``inf_Q ||G1 - G2 Q||_inf`` over stable ``Q`` for the
normalised graph symbols, by a bisection on a two-block Nehari problem whose
optimising ``Q`` is built and checked with :func:`~sawblade.lti.hinf_norm`.
Plants are python-control systems (continuous time); frequencies in rad/s.
"""

from __future__ import annotations

import math
import numbers
from typing import NamedTuple

import numpy as np
import scipy.linalg

from ..bounds import check_flag
from ..errors import NumericalError, SawbladeWarning, StudyError, collecting, warn
from ..progress import check_progress
from ..lti.norms import hinf_norm, hinf_norm_matrices
from ..lti.riccati import inverse_sqrt, ncf_riccati, psd_sqrt, refine_riccati
from ..lti.scaling import modal_scaled
from ..lti.minimal import minimal_realization
from ..lti.statespace import block_diagonal, matrices, same_shape, series_matrices, statespace

__all__ = ["DirectedGap", "directed_gap", "gap"]


class DirectedGap(NamedTuple):
    """Outcome of :func:`directed_gap` with ``full_output=True``."""

    value: float
    """``||G1 - G2 Q||_inf`` for the ``Q`` below, recomputed by :func:`hinf_norm`: the directed gap."""
    lower: float
    """A lower bound: ``||Psi||_inf``, or the largest ``gamma`` the bisection found infeasible."""
    Q: object
    """The stable ``m x m`` parameter (a ``control.StateSpace``) that attains ``value``."""


def _ss_sum(S1, S2, sign=1.0):
    """``(A, B, C, D)`` of ``S1 + sign S2``."""
    A1, B1, C1, D1 = S1
    A2, B2, C2, D2 = S2
    return block_diagonal(A1, A2), np.vstack([B1, B2]), np.hstack([C1, sign * C2]), D1 + sign * D2


def _graph_symbols(P, name):
    """Normalised right graph symbol ``[M; N]`` of ``P`` and its complement ``[-Nt, Mt]``.

    ``P = N M^-1 = Mt^-1 Nt`` are the normalised right and left coprime
    factorisations, built from the control and filter Riccati solutions ``X, Z``
    that :mod:`sawblade.control.loopshape` computes (``S = I + D^T D``,
    ``R = I + D D^T``):

        F = -S^-1 (D^T C + B^T X),  [M; N] = (A + B F, B S^-1/2, [F; C + D F], [I; D] S^-1/2),
        L = -(B D^T + Z C^T) R^-1,  [-Nt, Mt] = (A + L C, [-(B + L D), L], R^-1/2 C, R^-1/2 [-D, I]).

    On the imaginary axis ``[M; N]`` is an isometry and ``[-Nt, Mt]`` a
    co-isometry annihilating it. Both are returned as ``(A, B, C, D)``.
    """

    A, B, C, D = matrices(P, name)
    p, m = D.shape
    S, R = np.eye(m) + D.T @ D, np.eye(p) + D @ D.T
    X = Z = np.zeros((0, 0))
    if A.shape[0]:
        try:
            A, B, C = modal_scaled(A, B, C)
            X, Z = ncf_riccati(A, B, C, D)
        except NumericalError:  # hidden modes the Riccati equations cannot cope with: drop them
            A, B, C = minimal_realization(A, B, C, D)
            A, B, C = modal_scaled(A, B, C)
            X, Z = ncf_riccati(A, B, C, D)
    Si, Ri = inverse_sqrt(S), inverse_sqrt(R)
    F = -np.linalg.solve(S, D.T @ C + B.T @ X)
    L = -np.linalg.solve(R, D @ B.T + C @ Z).T
    right = (A + B @ F, B @ Si, np.vstack([F, C + D @ F]), np.vstack([np.eye(m), D]) @ Si)
    left = (A + L @ C, np.hstack([-(B + L @ D), L]), Ri @ C, Ri @ np.hstack([-D, np.eye(p)]))
    return right, left


def _truncate(A, B, C, D, atol=1e-12):
    """Balanced truncation of a stable ``(A, B, C, D)`` to its Hankel singular values above ``atol``.

    Removes the (near-)cancellations of series connections; the error in the
    H-infinity norm is at most twice the sum of the discarded values.
    """
    if A.shape[0] == 0:
        return A, B, C, D
    Lc = psd_sqrt(scipy.linalg.solve_continuous_lyapunov(A, -B @ B.T))
    Lo = psd_sqrt(scipy.linalg.solve_continuous_lyapunov(A.T, -C.T @ C))
    U, sv, Vt = np.linalg.svd(Lo @ Lc)
    r = int(np.count_nonzero(sv > atol))
    if r == A.shape[0]:
        return A, B, C, D
    if r == 0:
        return np.zeros((0, 0)), np.zeros((0, B.shape[1])), np.zeros((C.shape[0], 0)), D
    d = 1.0 / np.sqrt(sv[:r])
    T = Lc @ Vt[:r].T * d            # right projector
    Ti = (d[:, None] * U[:, :r].T) @ Lo  # left projector, Ti T = I
    return Ti @ A @ T, Ti @ B, C @ T, D


def _triangular_sylvester(T1, T2, rhs, trans2, sign):
    """``X`` with ``T1 X + sign X op(T2) = rhs`` for quasi-triangular (real Schur) ``T1, T2`` (LAPACK TRSYL)."""
    X, scale, info = scipy.linalg.lapack.dtrsyl(T1, T2, rhs, trana="N", tranb=trans2, isgn=sign)
    if info < 0:
        raise ValueError(f"TRSYL: illegal argument {-info}")
    return X / scale if scale != 1.0 else X


class _ModelMatching:
    """``inf_Q ||G1 - G2 Q||_inf`` over stable ``Q`` as a two-block Nehari problem.

    With ``[G2, G2c]`` unitary on the axis (``G2c^~ = [-Nt2, Mt2]``),
    ``||G1 - G2 Q|| = ||[R - Q; Psi]||`` with ``R = G2^~ G1`` and ``Psi = G2c^~ G1``
    (stable). For ``gamma > ||Psi||_inf`` let ``Phi`` be the outer spectral factor
    of ``gamma^2 I - Psi^~ Psi = Phi^~ Phi``; then some ``Q`` achieves
    ``||[R - Q; Psi]|| <= gamma`` iff ``||(R - Q) Phi^-1|| <= 1``, i.e. (Nehari) iff
    the Hankel norm of the antistable part of ``R Phi^-1`` is below 1.
    """

    def __init__(self, symbols1, symbols2):
        (self.G1, _), (self.G2, G2c) = symbols1, symbols2
        A1, B1, C1, D1 = self.G1
        A2, B2, C2, D2 = self.G2
        self.m = B1.shape[1]
        self.Psi = _truncate(*series_matrices(G2c, self.G1))
        self.psi = float(hinf_norm(statespace(*self.Psi))[0])
        # R = G2^~ G1, G2^~ = (-A2^T, -C2^T, B2^T, D2^T); split by W solving A2^T W + W A1 = C2^T C1
        n1, n2 = A1.shape[0], A2.shape[0]
        W = scipy.linalg.solve_sylvester(A2.T, A1, C2.T @ C1) if n1 and n2 else np.zeros((n2, n1))
        self.Ra = (-A2.T, W @ B1 - C2.T @ D1, B2.T)                    # antistable, strictly proper
        self.Rs = (A1, B1, D2.T @ C1 - B2.T @ W, D2.T @ D1)            # stable
        Aa, Ca = self.Ra[0], self.Ra[2]
        # observability Gramian of the mirror image (-Aa, ., Ca): it does not depend on gamma
        self.Qo = (scipy.linalg.solve_continuous_lyapunov(-Aa.T, -Ca.T @ Ca) if n2 else np.zeros((0, 0)))
        # a real Schur form of Aa, for the Sylvester and Lyapunov equations of every bisection step
        self._schur_a = scipy.linalg.schur(Aa, output="real") if n2 else None
        self._last = None  # (gamma, hankel(gamma)): parameter() asks for the step the bisection ended on

    def factor(self, gamma):
        """``(Phi, Phi^-1)`` as ``(A, B, C, D)``, or None if the Riccati solution is not accurate."""

        Ap, Bp, Cp, Dp = self.Psi
        Rg = gamma ** 2 * np.eye(self.m) - Dp.T @ Dp
        if np.min(np.linalg.eigvalsh(Rg)) <= 1e-14 * gamma ** 2:
            return None
        if Ap.shape[0]:
            # bounded-real equation A^T X + X A + (X B + C^T D) Rg^-1 (B^T X + D^T C) + C^T C = 0
            try:
                X = scipy.linalg.solve_continuous_are(Ap, Bp, Cp.T @ Cp, -Rg, s=Cp.T @ Dp)
            except (np.linalg.LinAlgError, ValueError):
                return None
            # accepted only if accurate, positive semidefinite and stabilising (checked as
            # Ar^T X + X Ar - X G X + Qr = 0 with G = -B Rg^-1 B^T)
            Ar = Ap + Bp @ np.linalg.solve(Rg, Dp.T @ Cp)
            Qr = Cp.T @ (np.eye(Dp.shape[0]) + Dp @ np.linalg.solve(Rg, Dp.T)) @ Cp
            X, reason = refine_riccati(Ar, -Bp @ np.linalg.solve(Rg, Bp.T), Qr, X)
            if reason is not None:
                return None
        else:
            X = np.zeros((0, 0))
        K = np.linalg.solve(Rg, Bp.T @ X + Dp.T @ Cp)
        Rh = psd_sqrt(Rg)
        Rhi = np.linalg.inv(Rh)
        return (Ap, Bp, -Rh @ K, Rh), (Ap + Bp @ K, Bp @ Rhi, K, Rhi)

    def hankel(self, gamma):
        """Hankel norm of the antistable part of ``R Phi^-1`` (inf where ``Phi`` fails) and its data."""
        if self._last is not None and self._last[0] == gamma:
            return self._last[1]
        result = self._hankel(gamma)
        self._last = (gamma, result)
        return result

    def _hankel(self, gamma):
        Aa, Ba, Ca = self.Ra
        fac = self.factor(gamma)
        if fac is None:
            return math.inf, None, None
        if Aa.shape[0] == 0:  # R is stable
            return 0.0, fac, None
        Af, Bf, Cf, Df = fac[1]
        Ta, U = self._schur_a
        # antistable part of Ra Phi^-1: (Aa, Ba Df + Y Bf, Ca, 0) with Aa Y - Y Af = Ba Cf
        if Af.shape[0]:
            Tf, V = scipy.linalg.schur(Af, output="real")
            Y = U @ _triangular_sylvester(Ta, Tf, U.T @ (Ba @ Cf) @ V, "N", -1) @ V.T
        else:
            Y = np.zeros((Aa.shape[0], 0))
        Bx = Ba @ Df + Y @ Bf
        # Aa Pc + Pc Aa^T = Bx Bx^T (the controllability Gramian of the mirror image)
        UB = U.T @ Bx
        Pc = U @ _triangular_sylvester(Ta, Ta, UB @ UB.T, "T", 1) @ U.T
        Pc = 0.5 * (Pc + Pc.T)
        Lc = psd_sqrt(Pc)
        h = math.sqrt(max(float(np.max(np.linalg.eigvalsh(Lc @ self.Qo @ Lc))), 0.0))
        return h, fac, (Y, Bx, Pc)

    def parameter(self, gamma):
        """A stable ``Q`` with ``||G1 - G2 Q||_inf <= gamma`` (``gamma`` feasible), as ``(A, B, C, D)``.

        ``Q = Rs + [(Af, Bf, -Ca Y, 0) + Q''] Phi``, where ``Q''`` is the stable
        suboptimal Nehari approximant of the antistable part ``Xa`` of
        ``R Phi^-1`` with ``Xa - Q''`` all-pass of norm 1, from Glover's (1984)
        all-pass dilation applied to the mirror image ``Xa(-s)``.

        The stable part shares its ``(Af, Bf)`` with ``Phi^-1 = (Af, Bf, K, Rh^-1)``, so
        ``(Af, Bf, -Ca Y, 0) Phi = (Ap, Bp, -Ca Y, 0)`` lives on the state of ``Phi`` (with
        ``Af = Ap + Bp K``: ``(sI - Af)^-1 Bp K (sI - Ap)^-1 = (sI - Af)^-1 - (sI - Ap)^-1``).
        The first states of ``Q`` are those of ``Rs``, i.e. ``(A1, B1)`` of ``G1``
        (:meth:`error_norm` uses that).
        """
        h, fac, data = self.hankel(gamma)
        if not h < 1.0:
            return None
        (Ap, Bp, Cphi, Dphi), _ = fac
        if data is None:  # R is stable: Q = R
            return self.Rs
        Aa, Ba, Ca = self.Ra
        Y, Bx, Pc = data
        # Glover's dilation of Y(s) = Xa(-s) = (-Aa, Bx, -Ca, 0) with rho = 1, U = I
        E = self.Qo @ Pc - np.eye(Aa.shape[0])
        Ah = np.linalg.solve(E, -Aa.T - self.Qo @ Aa @ Pc + Ca.T @ Bx.T)
        Bh = np.linalg.solve(E, self.Qo @ Bx - Ca.T)
        Ch = -Ca @ Pc + Bx.T
        # [(Af, Bf, -Ca Y, 0) + (-Ah, Bh, -Ch, -I)] Phi on the states (x_Phi, x_Nehari)
        npp, nh = Ap.shape[0], Ah.shape[0]
        A = np.block([[Ap, np.zeros((npp, nh))], [Bh @ Cphi, -Ah]])
        B = np.vstack([Bp, Bh @ Dphi])
        C = np.hstack([-Ca @ Y - Cphi, -Ch])
        return _ss_sum(self.Rs, (A, B, C, -Dphi))

    def error_norm(self, Q):
        """``||G1 - G2 Q||_inf`` by :func:`hinf_norm` (``inf`` if ``Q`` is not stable).

        A ``Q`` from :meth:`parameter` starts with the states ``(A1, B1)`` of ``G1``
        (those of ``Rs``): ``G1 - G2 Q`` is realised on one copy of them. The modal
        route of :func:`hinf_norm_matrices` certifies the norm on that realization;
        where it cannot, the minimal part (SLICOT TB01PD, kept only where its frequency
        response agrees with the full one) is what :func:`hinf_norm` sees.
        """
        A1, B1, C1, D1 = self.G1
        A2, B2, C2, D2 = self.G2
        Aq, Bq, Cq, Dq = Q
        n1, nq, n2 = A1.shape[0], Aq.shape[0], A2.shape[0]
        if (nq >= n1 and np.array_equal(Aq[:n1, :n1], A1) and np.array_equal(Bq[:n1], B1)
                and not np.any(Aq[:n1, n1:]) and not np.any(Aq[n1:, :n1])):
            A = np.block([[Aq, np.zeros((nq, n2))], [B2 @ Cq, A2]])
            B = np.vstack([Bq, B2 @ Dq])
            C = np.hstack([C1 - D2 @ Cq[:, :n1], -D2 @ Cq[:, n1:], -C2])
            D = D1 - D2 @ Dq
        else:
            A, B, C, D = _ss_sum(self.G1, series_matrices(self.G2, Q), -1.0)
        try:  # certified on the realization as it is (hidden modes do not change the norm)
            return float(hinf_norm_matrices(A, B, C, D, method="modal")[0])
        except NumericalError:
            pass
        with collecting():
            A, B, C = minimal_realization(A, B, C, D)  # falls back to the full realization itself
        with collecting() as caught:
            value = float(hinf_norm(statespace(A, B, C, D))[0])
        if value > 1e-8:  # below, the norm's own cross-checks disagree at rounding level only
            for message, category in caught:
                warn(message, category, stacklevel=4)
        return value


def directed_gap(P1, P2, tol=1e-8, full_output=False, progress=None):
    """Directed gap ``delta(P1, P2) = inf_Q ||G1 - G2 Q||_inf`` over stable ``Q``, in ``[0, 1]``.

    Parameters
    ----------
    P1, P2 : control.StateSpace or control.TransferFunction
        Continuous-time plants of the same shape (SISO or MIMO, proper, possibly
        unstable, poles on the imaginary axis allowed).
    tol : float
        Relative width of the final bisection bracket on ``gamma``.
    full_output : bool
        Return a :class:`DirectedGap` ``(value, lower, Q)`` instead of a float.
    progress : bool or None
        A tqdm bar on stderr over the stages; None: for plants of at least
        :data:`PROGRESS_STATES` states in all.

    Returns
    -------
    float or DirectedGap
        ``||G1 - G2 Q||_inf`` for the stable ``Q`` constructed, recomputed by
        :func:`hinf_norm` (an upper bound on the directed gap, within about
        ``tol`` of it); with ``full_output`` also the lower bound and ``Q``.

    Notes
    -----
    ``G_i = [M_i; N_i]`` is the normalised right graph symbol of ``P_i``
    (``P_i = N_i M_i^-1``, ``G_i^~ G_i = I``), from the Riccati solutions of
    :mod:`sawblade.control.loopshape`. With the complementary co-inner
    ``[-Nt2, Mt2]`` (normalised left coprime factors of ``P2``), ``[G2, G2c]``
    is unitary on the axis and the model-matching problem is the two-block
    Nehari problem

        inf_Q ||[R - Q; Psi]||_inf,   R = G2^~ G1,   Psi = [-Nt2, Mt2] G1 (stable).

    For ``gamma > ||Psi||_inf`` let ``Phi`` be the outer spectral factor of
    ``gamma^2 I - Psi^~ Psi`` (a bounded-real Riccati equation); ``gamma`` is
    achievable iff the Hankel norm of the antistable part of ``R Phi^-1`` is below
    1 (Nehari's theorem; Georgiou 1988). So ``delta = max(||Psi||_inf, gamma_*)``
    with ``gamma_*`` found by bisection on ``[||Psi||_inf, 1]``. At the upper end of
    the bracket a stable ``Q`` is built (the suboptimal Nehari solution from
    Glover's 1984 all-pass dilation, for which ``G1 - G2 Q`` is ``gamma`` times
    an inner function), and ``||G1 - G2 Q||_inf`` is recomputed by
    :func:`hinf_norm`; that is the value returned. No H-infinity synthesis
    routine is used: on this problem SLICOT's SB10AD (``control.hinfsyn``)
    was seen to return a ``gamma`` below ``||Psi||_inf``, a lower bound, when the
    optimum is ``||Psi||_inf`` (as it often is). ``||Psi(j omega)||`` is the
    pointwise chordal distance ``kappa(P1(j omega), P2(j omega))``, so the directed
    gap is at least its supremum, the nu-gap where the winding condition holds.

    Cost and size: each bisection step (about ``log2(1 / tol)``, so ~27, where the
    optimum is above ``||Psi||_inf``) solves a Riccati equation of the order of ``Psi``
    (at most ``n1 + n2``) and a Sylvester and a Lyapunov equation of order ``n2``
    (``n_i`` the McMillan degrees) on a Schur form of ``A2`` computed once; a step the
    bisection ended on is not repeated when ``Q`` is built. ``Q`` has order
    ``n1 + n(Psi) + n2`` (the stable part of ``R Phi^-1`` lives on the states of
    ``Phi``) and ``G1 - G2 Q`` is realised on one copy of the states of ``G1``, order
    ``n(Q) + n2``; its H-infinity norm is certified on the modal route of
    :func:`~sawblade.lti.hinf_norm` (a nearly all-pass response included), else by the
    full route on its minimal realization. That norm dominates: the 62-state narrow-rig
    plants at two speeds take about 1.5 s for :func:`gap` (both directed gaps, the graph
    symbols of each plant computed once), against about 17 s for the implementation
    before. ``progress`` (None: for plants of at least :data:`PROGRESS_STATES` states
    in all) shows a bar on stderr over the stages. Near the optimum ``Q`` has
    poles close to the imaginary axis; if it cannot be certified at the
    bracket's upper end, ``gamma`` is raised by relative steps of 1e-9 up to 1e-3.

    References: T. T. Georgiou, On the computation of the gap metric, Systems
    Control Lett. 11 (1988) 253-257; T. T. Georgiou, M. C. Smith, Optimal
    robustness in the gap metric, IEEE Trans. Automat. Control 35 (1990) 673-686;
    K. Glover, Int. J. Control 39 (1984) 1115-1193.

    Examples
    --------
    The directed gaps differ when the gap is 1:

    >>> import control as ct
    >>> from sawblade.robust import directed_gap
    >>> P1, P2 = ct.tf(0.1, [1, 1]), ct.tf(0.1, [1, -1])
    >>> round(directed_gap(P1, P2), 6), round(directed_gap(P2, P1), 6)
    (1.0, 0.19802)
    """
    _check(P1, P2, tol, progress)
    full_output = check_flag("full_output", full_output)
    with _Progress(P1, P2, progress, 1) as bar:
        return _directed(_graph_symbols(P1, "P1"), _graph_symbols(P2, "P2"), tol, full_output, bar)


def _check(P1, P2, tol, progress):
    check_progress(progress)
    if isinstance(tol, bool) or not isinstance(tol, numbers.Real) or not (0 < tol < 0.1):
        raise StudyError(f"tol = {tol!r}: must lie in (0, 0.1)")
    M1, M2 = same_shape(P1, P2)
    return M1[0].shape[0] + M2[0].shape[0]


#: a gap between plants of at least this many states in all shows its progress (``progress=None``)
PROGRESS_STATES = 60


class _Progress:
    """A tqdm bar on stderr over the stages of one or two directed gaps (or nothing)."""

    def __init__(self, P1, P2, progress, directions):
        states = matrices(P1, "P1")[0].shape[0] + matrices(P2, "P2")[0].shape[0]
        if progress is None:
            progress = states >= PROGRESS_STATES
        self.bar = None
        if progress:
            import sys

            from tqdm.auto import tqdm

            self.bar = tqdm(total=4 * directions, desc=f"gap ({states} states)", unit="stage", file=sys.stderr,
                            leave=False)

    def stage(self, text):
        if self.bar is not None:
            self.bar.set_postfix_str(text, refresh=False)
            self.bar.update(1)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if self.bar is not None:
            self.bar.close()


def _directed(symbols1, symbols2, tol, full_output, bar, label="P1 -> P2"):
    """:func:`directed_gap` from the two plants' graph symbols (:func:`_graph_symbols`)."""
    mm = _ModelMatching(symbols1, symbols2)
    bar.stage(f"{label}: bisection on gamma")
    m = mm.m
    lower = mm.psi
    upper = 1.0
    if lower < 1.0 - 1e-12:
        start = max(lower * (1.0 + tol), 1e-10)
        if mm.hankel(start)[0] < 1.0:
            upper = start
        else:
            lower = start
            for _ in range(200):
                if upper - lower <= tol * upper:
                    break
                mid = 0.5 * (lower + upper)
                if mm.hankel(mid)[0] < 1.0:
                    upper = mid
                else:
                    lower = mid
    bar.stage(f"{label}: the parameter Q")
    zero = (np.zeros((0, 0)), np.zeros((0, m)), np.zeros((m, 0)), np.zeros((m, m)))
    best, Q = 1.0, zero  # Q = 0 attains ||G1||_inf = 1 (G1 is inner)
    if upper < 1.0:
        for step in (0.0, 1e-9, 1e-7, 1e-5, 1e-3):
            g = min(upper * (1.0 + step), 1.0)
            candidate = mm.parameter(g)
            if candidate is None:
                continue
            poles = np.linalg.eigvals(candidate[0]) if candidate[0].size else np.zeros(0)
            if poles.size and np.max(poles.real) >= 0:
                continue
            bar.stage(f"{label}: ||G1 - G2 Q||_inf")
            value = mm.error_norm(candidate)
            if value < best:
                best, Q = value, candidate
            if value <= g * (1.0 + 1e-6) + 1e-9:
                break
        if best > upper * (1.0 + 1e-3) + 1e-9:
            warn(f"directed gap: no stable Q was certified near gamma = {upper:.9g}; returning the "
                 f"value {best:.9g} that was", SawbladeWarning, stacklevel=3)
    if best < lower * (1.0 - 1e-6):
        warn(f"directed gap: ||G1 - G2 Q|| = {best:.9g} is below the lower bound {lower:.9g}",
             SawbladeWarning, stacklevel=3)
    bar.stage(f"{label}: done")
    best = float(min(max(best, 0.0), 1.0))
    if not full_output:
        return best
    return DirectedGap(best, float(min(lower, best)), statespace(*Q))


def gap(P1, P2, tol=1e-8, progress=None):
    """The gap metric ``delta_g(P1, P2) = max(delta(P1, P2), delta(P2, P1))``, in ``[0, 1]``.

    Parameters
    ----------
    P1, P2 : control.StateSpace or control.TransferFunction
        Continuous-time plants of the same shape (SISO or MIMO).
    tol : float
        Relative accuracy of each directed gap (see :func:`directed_gap`).
    progress : bool or None
        As in :func:`directed_gap`.

    Returns
    -------
    float
        The larger of the two directed gaps (:func:`directed_gap`); each is the
        recomputed ``||G_i - G_j Q||_inf`` of a stable ``Q``.

    Notes
    -----
    Both directed gaps are computed: they are equal when the gap is below 1
    (Georgiou and Smith 1990) but not in general otherwise. The gap is a metric
    on plants, ``delta_nu(P1, P2) <= delta_g(P1, P2)`` (:func:`nugap`), static
    gains are at the chordal distance ``|k1 - k2| / sqrt((1 + k1^2)(1 + k2^2))``,
    and a controller ``K`` stabilising ``P1`` with ``b(P1, K) > delta_g(P1, P2)``
    (:func:`stability_margin`) stabilises ``P2``. Costs twice
    :func:`directed_gap`.

    Examples
    --------
    >>> import control as ct, sawblade as sb
    >>> round(sb.gap(ct.tf(1, [1, 1]), ct.tf(2, [1, 1])), 6), round(sb.gap(2.0, 3.0), 6)
    (0.333333, 0.141421)
    """
    _check(P1, P2, tol, progress)
    with _Progress(P1, P2, progress, 2) as bar:
        symbols1, symbols2 = _graph_symbols(P1, "P1"), _graph_symbols(P2, "P2")  # each plant's once
        return max(_directed(symbols1, symbols2, tol, False, bar, "P1 -> P2"),
                   _directed(symbols2, symbols1, tol, False, bar, "P2 -> P1"))
