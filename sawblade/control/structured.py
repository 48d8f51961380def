"""Fixed-order, fixed-structure controllers for several plants at once (non-smooth multi-model synthesis).

The problem (MODEL.md section 7, "Designing for the envelope"): over the
parameters ``theta`` of a controller ``K(theta)`` of fixed order and
structure, for ``u = -K y``,

    minimise   max_i  f_i(theta)       f_i: peak gain (H-infinity norm) or H2 norm of plant i's loop
    subject to every loop i stable, with spectral abscissa  alpha_i(theta) <= -decay,

where loop ``i`` maps the disturbance forces ``w`` to the deflections ``z`` of

    x' = A_i x + B1_i w + B2_i u,   z = C1_i x,   y = C2_i x,

(no feedthroughs: a force does not reach a sensor or a deflection directly).
The closed loop is ``x_cl' = Acl x_cl + Bcl w``, ``z = Ccl x_cl``,

    Acl = [[A - B2 Dk C2, -B2 Ck], [Bk C2, Ak]],   Bcl = [B1; 0],   Ccl = [C1, 0],

so only ``Acl`` depends on the controller, and every gradient is a gradient
with respect to ``Acl`` pulled back through four blocks
(:func:`controller_gradient`):

* peak gain: ``sigma(theta) = sigma_max(T(j w*))`` at the peak frequency
  ``w*``; with ``u, v`` its singular vectors, ``l = u^H Ccl R``, ``r = R Bcl v``,
  ``R = (j w* I - Acl)^-1``: ``d sigma / d Acl = Re(l^T r^T)`` (one complex
  LU at the peak; ``d sigma / d w = 0`` there). The peak itself is found by a
  sweep of the modal sum from the closed loop's eigendecomposition
  (:class:`sawblade.lti.frequency.ModalResponse`) refined by
  :func:`sawblade.lti.frequency.maximise`; the final design is re-checked with
  the certified :func:`sawblade.lti.norms.hinf_norm`.
* H2: ``J^2 = trace(Ccl Wc Ccl^T)`` with the controllability and
  observability gramians ``Wc``, ``Wo`` (two Lyapunov solves):
  ``d J / d Acl = Wo Wc / J``.
* spectral abscissa: ``Re lambda_k`` of the rightmost eigenvalue with right
  and left eigenvectors ``x``, ``y^H = e_k^T V^-1``: ``d Re lambda / d Acl =
  Re(conj(y) x^T)``.

Each ``f_i`` is differentiable almost everywhere; the maximum is not (a kink
wherever two points or two peaks tie), which is handled as HIFOO does (Burke,
Henrion, Lewis and Overton 2006; Lewis and Overton 2013): BFGS with a weak
Wolfe line search (bisection and doubling) on ``F(theta) = max_i log f_i``,
``+inf`` where a loop violates the decay constraint (the barrier), after a
first phase that minimises ``max_i alpha_i`` from an unstable start. The
log makes the objective scale free and keeps the maximiser (monotone).

Parametrisations (:class:`StateSpaceStructure`, :class:`RateStructure`,
:class:`StaticStructure`) map ``theta`` to ``(Ak, Bk, Ck, Dk)`` and pull
matrix gradients back to ``theta``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from ..errors import NumericalError, StudyError
from ..lti.frequency import ModalResponse, SchurResponse, conditioned_lu, maximise, sweep_grid, MODAL_CONDITION
from ..lti.scaling import balance
from ..lti.statespace import matrices, statespace

__all__ = ["LoopPoint", "loop_point", "StateSpaceStructure", "RateStructure", "StaticStructure", "PointMeasure",
           "abscissa_gradient", "measure", "controller_gradient", "command_output", "MultiModelObjective",
           "Optimisation", "bfgs_max", "minimise_worst", "OBJECTIVES", "DEMAND_TARGET"]

OBJECTIVES = ("peak_gain", "h2")


@dataclass(frozen=True)
class LoopPoint:
    """One plant of the multi-model problem, state-scaled (a diagonal similarity of its states).

    Attributes
    ----------
    A, B1, B2, C1, C2 : ndarray
        State matrix; disturbance and control inputs; performance and measured outputs.
    label : dict
        Where it came from (e.g. ``{"speed": 30.0, "tension": 300.0}``).
    """

    A: np.ndarray
    B1: np.ndarray
    B2: np.ndarray
    C1: np.ndarray
    C2: np.ndarray
    label: dict = field(default_factory=dict)

    @property
    def sizes(self):
        """``(states, controls, measurements)``."""
        return self.A.shape[0], self.B2.shape[1], self.C2.shape[0]


def loop_point(A, B1, B2, C1, C2, label=None):
    """A :class:`LoopPoint` with its states balanced once (:func:`sawblade.lti.scaling.balance`)."""
    A, B1, B2, C1, C2 = (np.asarray(M, dtype=float) for M in (A, B1, B2, C1, C2))
    w, m = B1.shape[1], B2.shape[1]
    Ab, Bb, Cb = balance(A, np.hstack([B1, B2]), np.vstack([C1, C2]))
    z = C1.shape[0]
    return LoopPoint(Ab, Bb[:, :w], Bb[:, w:w + m], Cb[:z], Cb[z:], dict(label or {}))


def closed_loop(point, Ak, Bk, Ck, Dk):
    """``(Acl, Bcl, Ccl)`` of ``u = -K y`` (states of the plant, then of the controller)."""
    A, B1, B2, C1, C2 = point.A, point.B1, point.B2, point.C1, point.C2
    n, nk = A.shape[0], Ak.shape[0]
    Acl = np.empty((n + nk, n + nk))
    Acl[:n, :n] = A - B2 @ Dk @ C2
    Acl[:n, n:], Acl[n:, :n], Acl[n:, n:] = -B2 @ Ck, Bk @ C2, Ak
    Bcl = np.vstack([B1, np.zeros((nk, B1.shape[1]))])
    Ccl = np.hstack([C1, np.zeros((C1.shape[0], nk))])
    return Acl, Bcl, Ccl


def command_output(point, Ck, Dk):
    """``Cu`` with ``u = Cu x_cl``: the commands of ``u = -K y`` on the closed-loop state of :func:`closed_loop`."""
    return -np.hstack([Dk @ point.C2, Ck])


def controller_gradient(point, G):
    """Pull ``dF / dAcl`` back to ``(dF/dAk, dF/dBk, dF/dCk, dF/dDk)``."""
    n = point.A.shape[0]
    G11, G12, G21, G22 = G[:n, :n], G[:n, n:], G[n:, :n], G[n:, n:]
    return G22, G21 @ point.C2.T, -point.B2.T @ G12, -point.B2.T @ G11 @ point.C2.T


# ----------------------------------------------------------------------------------------------
# Parametrisations


class StaticStructure:
    """``K = Dk`` (order 0): ``theta = vec(Dk) / scale``."""

    name = "static"

    def __init__(self, nu, ny, scale=1.0):
        self.order, self.nu, self.ny, self.scale = 0, int(nu), int(ny), float(scale)
        self.size = self.nu * self.ny

    def matrices(self, theta):
        return (np.zeros((0, 0)), np.zeros((0, self.ny)), np.zeros((self.nu, 0)),
                self.scale * np.asarray(theta, dtype=float).reshape(self.nu, self.ny))

    def pullback(self, theta, gA, gB, gC, gD):
        return self.scale * gD.ravel()

    def theta_of(self, Ak, Bk, Ck, Dk):
        if Ak.shape[0]:
            raise StudyError("a static structure takes a controller without states")
        return Dk.ravel() / self.scale


class StateSpaceStructure:
    """Free ``Ak, Bk, Ck`` (and ``Dk`` with ``feedthrough``), each entry scaled to order one.

    ``Ak = a Ahat``, ``Bk = b Bhat``, ``Ck = c Chat``, ``Dk = d Dhat`` with ``theta =
    [vec Ahat, vec Bhat, vec Chat(, vec Dhat)]``. This is HIFOO's parametrisation:
    it is not identifiable (any similarity of the controller's states gives the
    same ``K``, ``order^2`` directions along which ``F`` is flat), which does not
    hinder BFGS (its steps stay in the span of the gradients) and keeps every
    ``K`` of the order reachable; a canonical form (modal or companion) would be
    minimal but singular wherever two controller poles meet, which optima of
    minimax problems often do. The scales come from the start (balanced), so
    that one unit of each parameter is a comparable change of ``K``.
    """

    name = "statespace"

    def __init__(self, order, nu, ny, scales=(1.0, 1.0, 1.0, 1.0), feedthrough=False):
        self.order, self.nu, self.ny = int(order), int(nu), int(ny)
        self.scales = tuple(float(s) for s in scales)
        self.feedthrough = bool(feedthrough)
        n, m, p = self.order, self.nu, self.ny
        self._split = np.cumsum([n * n, n * p, m * n] + ([m * p] if self.feedthrough else []))
        self.size = int(self._split[-1])

    def matrices(self, theta):
        n, m, p = self.order, self.nu, self.ny
        a, b, c, d = self.scales
        theta = np.asarray(theta, dtype=float)
        parts = np.split(theta, self._split[:-1])
        Dk = d * parts[3].reshape(m, p) if self.feedthrough else np.zeros((m, p))
        return a * parts[0].reshape(n, n), b * parts[1].reshape(n, p), c * parts[2].reshape(m, n), Dk

    def pullback(self, theta, gA, gB, gC, gD):
        a, b, c, d = self.scales
        out = [a * gA.ravel(), b * gB.ravel(), c * gC.ravel()]
        if self.feedthrough:
            out.append(d * gD.ravel())
        return np.concatenate(out)

    def theta_of(self, Ak, Bk, Ck, Dk):
        a, b, c, d = self.scales
        if Ak.shape[0] != self.order:
            raise StudyError(f"the start has {Ak.shape[0]} states; the structure has order {self.order}")
        parts = [Ak.ravel() / a, Bk.ravel() / b, Ck.ravel() / c]
        if self.feedthrough:
            parts.append(Dk.ravel() / d)
        elif np.any(Dk):
            raise StudyError("the start has a feedthrough D; use feedthrough = True or a strictly proper start")
        return np.concatenate(parts)

    @classmethod
    def around(cls, K, feedthrough=False):
        """The structure of a controller's order with scales from its balanced realisation, and its theta."""
        Ak, Bk, Ck, Dk = balanced_controller(K)
        n = Ak.shape[0]
        a = max(float(np.max(np.abs(np.linalg.eigvals(Ak)))) if n else 1.0, 1e-300)
        b = max(float(np.sqrt(np.mean(Bk**2))) if Bk.size else 1.0, 1e-300)
        c = max(float(np.sqrt(np.mean(Ck**2))) if Ck.size else 1.0, 1e-300)
        d = max(float(np.max(np.abs(Dk))) if Dk.size and np.any(Dk) else b * c / a, 1e-300)
        structure = cls(n, Dk.shape[0], Dk.shape[1], (a, b, c, d), feedthrough)
        return structure, structure.theta_of(Ak, Bk, Ck, Dk if feedthrough else 0.0 * Dk)


def balanced_controller(K):
    """``(Ak, Bk, Ck, Dk)`` of a controller in a realisation whose gramians are equal where it is stable
    (square-root balancing), else state-scaled; the transfer function is unchanged."""
    Ak, Bk, Ck, Dk = (np.asarray(M, dtype=float) for M in matrices(K))
    n = Ak.shape[0]
    if n == 0:
        return Ak, Bk, Ck, Dk
    Ak, Bk, Ck = balance(Ak, Bk, Ck)
    if np.max(np.linalg.eigvals(Ak).real) < 0:
        try:
            Wc = scipy.linalg.solve_continuous_lyapunov(Ak, -Bk @ Bk.T)
            Wo = scipy.linalg.solve_continuous_lyapunov(Ak.T, -Ck.T @ Ck)
            Lc = np.linalg.cholesky(0.5 * (Wc + Wc.T))
            Lo = np.linalg.cholesky(0.5 * (Wo + Wo.T))
            U, s, Vt = np.linalg.svd(Lo.T @ Lc)
            if s[-1] > 1e-10 * s[0]:
                T = Lc @ Vt.T / np.sqrt(s)
                Ti = (U / np.sqrt(s)).T @ Lo.T
                return Ti @ Ak @ T, Ti @ Bk, Ck @ T, Dk
        except (np.linalg.LinAlgError, ValueError):
            pass
    return Ak, Bk, Ck, Dk


class RateStructure:
    """Rate feedback with a second-order roll-off: ``theta = (g / g0, log(w_r / w0), log zeta_r)``.

    Each channel ``k`` (actuator ``k`` paired with sensor ``k``) is
    ``K_k(s) = sign_k g s w_r^2 / (s^2 + 2 zeta_r w_r s + w_r^2)`` (position
    sensors; ``w_r^2 / (...)`` for velocity sensors), one gain, roll-off and
    damping shared by all channels, realised as :func:`sawblade.control.rate_feedback`
    does. The logarithms keep ``w_r`` and ``zeta_r`` positive.
    """

    name = "rate"

    def __init__(self, channels, signs=None, measures="position", gain_scale=1.0, frequency_scale=1.0):
        self.nu = self.ny = int(channels)
        self.order, self.size = 2 * self.nu, 3
        self.signs = np.ones(self.nu) if signs is None else np.asarray(signs, dtype=float)
        self.kinds = [measures] * self.nu if isinstance(measures, str) else list(measures)
        self.g0, self.w0 = float(gain_scale), float(frequency_scale)

    def matrices(self, theta):
        g, wr, zr = self.g0 * theta[0], self.w0 * math.exp(theta[1]), math.exp(theta[2])
        m = self.nu
        Ak, Bk, Ck = np.zeros((2 * m, 2 * m)), np.zeros((2 * m, m)), np.zeros((m, 2 * m))
        for k in range(m):
            i = 2 * k
            Ak[i:i + 2, i:i + 2] = [[0.0, wr], [-wr, -2.0 * zr * wr]]
            Bk[i + 1, k] = wr
            if self.kinds[k] == "position":
                Ck[k, i + 1] = self.signs[k] * g * wr
            else:
                Ck[k, i] = self.signs[k] * g
        return Ak, Bk, Ck, np.zeros((m, m))

    def pullback(self, theta, gA, gB, gC, gD):
        g, wr, zr = self.g0 * theta[0], self.w0 * math.exp(theta[1]), math.exp(theta[2])
        dg = dw = dz = 0.0
        for k in range(self.nu):
            i = 2 * k
            # d/d wr of the entries, times wr (d/d log wr)
            dw += wr * (gA[i, i + 1] - gA[i + 1, i] - 2.0 * zr * gA[i + 1, i + 1] + gB[i + 1, k])
            dz += -2.0 * zr * wr * gA[i + 1, i + 1]
            if self.kinds[k] == "position":
                dg += self.signs[k] * wr * gC[k, i + 1]
                dw += self.signs[k] * g * wr * gC[k, i + 1]
            else:
                dg += self.signs[k] * gC[k, i]
        return np.array([self.g0 * dg, dw, dz])

    def theta_of(self, g, wr, zr):
        return np.array([g / self.g0, math.log(wr / self.w0), math.log(zr)])


def as_controller(structure, theta, nu=None, ny=None):
    """The python-control ``StateSpace`` of ``theta`` (for ``u = -K y``)."""
    Ak, Bk, Ck, Dk = structure.matrices(theta)
    return statespace(Ak, Bk, Ck, Dk, inputs=[f"sensor[{k}]" for k in range(Dk.shape[1])],
                      outputs=[f"actuator[{k}]" for k in range(Dk.shape[0])])


# ----------------------------------------------------------------------------------------------
# One point: spectral abscissa, peak gain or H2 norm, with gradients with respect to Acl


@dataclass
class PointMeasure:
    """What one loop gives: ``alpha`` [1/s] and its ``dalpha`` (w.r.t. ``Acl``); ``value`` (peak gain or
    H2 norm, inf when unstable), ``omega`` [rad/s] of the peak, ``dvalue`` (w.r.t. ``Acl``, None when unstable);
    when asked, ``demand``, the peak gain from the disturbances to the commands ``u`` [command unit / N] (inf when
    unstable), and ``ddemand``, its gradient w.r.t. ``(Ak, Bk, Ck, Dk)`` (the commands' output matrix depends on
    the controller, so it is pulled back here)."""

    alpha: float
    dalpha: np.ndarray
    value: float = math.inf
    omega: float = math.nan
    dvalue: np.ndarray = None
    demand: float = math.inf
    ddemand: tuple = None


def _peak_gradient(Acl, Bcl, Ccl, omega, output=False):
    """``(sigma_max(T(j w)), d sigma / d Acl)`` by one complex LU of ``j w I - Acl``; with ``output``, also
    ``d sigma / d Ccl = Re(conj(u) (R Bcl v)^T)``."""
    N = Acl.shape[0]
    lu = scipy.linalg.lu_factor(1j * omega * np.eye(N) - Acl, check_finite=False)
    X = scipy.linalg.lu_solve(lu, Bcl.astype(complex), check_finite=False)       # R Bcl
    T = Ccl @ X
    U, s, Vh = np.linalg.svd(T)
    u, v = U[:, 0], Vh[0].conj()
    r = X @ v
    lt = scipy.linalg.lu_solve(lu, Ccl.T @ u.conj(), trans=1, check_finite=False)  # (u^H Ccl R)^T
    if output:
        return float(s[0]), np.real(np.outer(lt, r)), np.real(np.outer(u.conj(), r))
    return float(s[0]), np.real(np.outer(lt, r))


def _response(Acl, Bcl, C, lam, V, factored):
    """The frequency response of ``(Acl, Bcl, C)``: modal sums where ``V`` is well conditioned, else Schur."""
    D = np.zeros((C.shape[0], Bcl.shape[1]))
    if factored is not None:
        return ModalResponse(Acl, Bcl, C, D, lam, V, factored[0], 1.0 / factored[1])
    return SchurResponse(Acl, Bcl, C, D)


def _peak(response, lam):
    """The frequency [rad/s] of the largest singular value of a stable loop's response (0 when none is found)."""
    _, omega = maximise(response.sigma_max, sweep_grid(lam, points_per_decade=10), jump=0.05, peaks=4, zooms=8)
    return 0.0 if not np.isfinite(omega) else omega


def _demand(point, Ak, Bk, Ck, Dk, Acl, Bcl, lam, V, factored, gradient):
    """``(peak gain from the disturbances to the commands, its gradient w.r.t. (Ak, Bk, Ck, Dk) or None)``.

    ``sigma = sigma_max(Cu (j w I - Acl)^-1 Bcl)`` at its peak, with ``Cu = -[Dk C2, Ck]``
    (:func:`command_output`): through ``Acl`` as the peak gain, and directly through ``Cu``:
    ``d sigma / d Ck = -S[:, n:]``, ``d sigma / d Dk = -S[:, :n] C2^T`` with ``S = d sigma / d Cu``.
    """
    Cu = command_output(point, Ck, Dk)
    omega = _peak(_response(Acl, Bcl, Cu, lam, V, factored), lam)
    if not gradient:
        return _peak_gradient(Acl, Bcl, Cu, omega)[0], None
    value, GA, S = _peak_gradient(Acl, Bcl, Cu, omega, output=True)
    n = point.A.shape[0]
    gA, gB, gC, gD = controller_gradient(point, GA)
    return value, (gA, gB, gC - S[:, n:], gD - S[:, :n] @ point.C2.T)


def abscissa_gradient(Acl, lam, V, k, factored=None):
    """``d Re lambda_k / d Acl = Re(y x^T)`` (``x = V[:, k]``, ``y^T`` row ``k`` of ``V^-1``) of a simple eigenvalue.

    ``factored``: :func:`sawblade.lti.frequency.conditioned_lu` of ``V`` (None:
    the left eigenvector from a second decomposition, for an ill-conditioned ``V``).
    """
    if factored is not None:
        y = scipy.linalg.lu_solve(factored[0], np.eye(V.shape[0])[:, k].astype(complex), trans=1,
                                  check_finite=False)       # row k of V^-1, as a column
        return np.real(np.outer(y, V[:, k]))
    w, vl, vr = scipy.linalg.eig(Acl, left=True, right=True, check_finite=False)
    j = int(np.argmin(np.abs(w - lam[k])))
    x, yl = vr[:, j], vl[:, j]
    return np.real(np.outer(yl.conj(), x) / np.vdot(yl, x))


def measure(point, Ak, Bk, Ck, Dk, objective="peak_gain", decay=0.0, gradient=True, demand=False):
    """Spectral abscissa and objective of one loop, with gradients w.r.t. the closed-loop state matrix.

    The objective (and with ``demand`` the commands' peak gain, :func:`_demand`) is computed only where
    ``alpha < -decay``.
    """
    Acl, Bcl, Ccl = closed_loop(point, Ak, Bk, Ck, Dk)
    lam, V = scipy.linalg.eig(Acl, check_finite=False)
    if not (np.all(np.isfinite(lam)) and np.all(np.isfinite(V))):
        raise NumericalError("the closed loop's eigendecomposition failed (non-finite controller?)")
    k = int(np.argmax(lam.real))
    factored = conditioned_lu(V, MODAL_CONDITION)
    dalpha = abscissa_gradient(Acl, lam, V, k, factored) if gradient else None
    out = PointMeasure(float(lam[k].real), dalpha)
    if not out.alpha < -decay:
        return out
    if demand:
        out.demand, out.ddemand = _demand(point, Ak, Bk, Ck, Dk, Acl, Bcl, lam, V, factored, gradient)
    if objective == "peak_gain":
        omega = _peak(_response(Acl, Bcl, Ccl, lam, V, factored), lam)
        out.value, G = _peak_gradient(Acl, Bcl, Ccl, omega)
        out.omega = float(omega)
        out.dvalue = G if gradient else None
    elif objective == "h2":
        Ab, Bb, Cb = Acl, Bcl, Ccl
        Wc = scipy.linalg.solve_continuous_lyapunov(Ab, -Bb @ Bb.T)
        Wo = scipy.linalg.solve_continuous_lyapunov(Ab.T, -Cb.T @ Cb)
        J = math.sqrt(max(float(np.trace(Cb @ Wc @ Cb.T)), 0.0))
        out.value = J
        out.dvalue = (Wo @ Wc) / J if gradient and J > 0 else (np.zeros_like(Acl) if gradient else None)
    else:
        raise StudyError(f"objective = {objective!r}: expected one of {', '.join(map(repr, OBJECTIVES))}")
    return out


# ----------------------------------------------------------------------------------------------
# The max-function over points


class MultiModelObjective:
    """``F(theta) = max_i log f_i(theta)`` (phase ``"performance"``), ``max_i alpha_i + decay``
    (phase ``"stabilise"``) or ``max_i log(d_i / demand)`` (phase ``"demand"``), with a gradient of the active
    point; counts and times its work.

    ``demand`` [command unit / N], optional: a bound on every point's peak gain ``d_i`` from the disturbances to
    the commands; phase ``"performance"`` is ``inf`` where a point exceeds it (a barrier, as for the decay).
    """

    def __init__(self, points, structure, objective="peak_gain", decay=0.0, demand=None):
        if objective not in OBJECTIVES:
            raise StudyError(f"objective = {objective!r}: expected one of {', '.join(map(repr, OBJECTIVES))}")
        if demand is not None and not (math.isfinite(demand) and demand > 0):
            raise StudyError(f"demand = {demand!r}: the bound on the commands' peak gain must be finite and > 0")
        self.points, self.structure = list(points), structure
        self.objective, self.decay = objective, float(decay)
        self.demand = None if demand is None else float(demand)
        self.evaluations, self.loops, self.seconds_loops, self.seconds_gradients = 0, 0, 0.0, 0.0
        self.active = 0

    def measures(self, theta, gradient=True, phase="performance", bound=math.inf):
        """One :class:`PointMeasure` per point; None as soon as one point's term of ``phase`` exceeds ``bound``.

        The last active point is measured first (where a trial step fails, it is usually the one that fails).
        """
        Ak, Bk, Ck, Dk = self.structure.matrices(theta)
        start = time.perf_counter()
        out = [None] * len(self.points)
        order = [self.active] + [i for i in range(len(self.points)) if i != self.active]
        try:
            for i in order:
                out[i] = measure(self.points[i], Ak, Bk, Ck, Dk, self.objective, self.decay, gradient,
                                 self.demand is not None)
                self.loops += 1
                if self._term(out[i], phase) > bound + 1e-12 * (abs(bound) + 1.0):   # past rounding: F > bound
                    return None
        finally:
            self.seconds_loops += time.perf_counter() - start
        return out

    def _term(self, v, phase):
        """One point's term of the max-function in ``phase`` (inf outside the domain)."""
        if phase == "stabilise":
            return v.alpha + self.decay
        if phase == "demand":
            if v.ddemand is None:
                return math.inf
            return math.log(v.demand / self.demand) if v.demand > 0 else -math.inf
        if v.dvalue is None or (self.demand is not None and v.demand > self.demand):
            return math.inf
        return math.log(v.value) if v.value > 0 else -math.inf

    def __call__(self, theta, phase="performance", bound=math.inf):
        """``(F, dF/dtheta, index of the active point)``; ``F = inf`` (gradient None) outside the domain.

        With ``bound``, the points are measured until one's term exceeds it; then ``(inf, None, -1)``
        (``F > bound``: a line search's trial step that fails its sufficient decrease, decided without
        the other points).
        """
        self.evaluations += 1
        if not np.all(np.isfinite(theta)):
            return math.inf, None, -1
        try:
            values = self.measures(theta, phase=phase, bound=bound)
        except (NumericalError, np.linalg.LinAlgError, ValueError):
            return math.inf, None, -1
        if values is None:
            return math.inf, None, -1
        start = time.perf_counter()
        if phase == "stabilise":
            alphas = [v.alpha for v in values]
            i = int(np.argmax(alphas))
            G, F = values[i].dalpha, alphas[i] + self.decay
        else:
            logs = [self._term(v, phase) for v in values]
            if math.inf in logs:
                return math.inf, None, -1
            i = int(np.argmax(logs))
            if phase == "demand":
                grad = self.structure.pullback(theta, *(g / values[i].demand for g in values[i].ddemand))
                self.seconds_gradients += time.perf_counter() - start
                self.active = i
                return float(logs[i]), grad, i
            F, G = logs[i], values[i].dvalue / values[i].value
        grad = self.structure.pullback(theta, *controller_gradient(self.points[i], G))
        self.seconds_gradients += time.perf_counter() - start
        self.active = i
        return float(F), grad, i


@dataclass
class Optimisation:
    """One BFGS run: final ``theta``, ``value`` of the max-function, ``history`` of (iteration, value,
    evaluations), the ``reason`` it stopped."""

    theta: np.ndarray
    value: float
    history: list
    reason: str
    iterations: int


def _weak_wolfe(fun, x, f, g, d, c1=1e-4, c2=0.9, max_steps=40, bounded=False):
    """Lewis-Overton weak Wolfe line search by bisection and doubling; ``(t, x, f, g)`` or None.

    ``bounded``: ``fun`` takes ``bound=``, the sufficient-decrease level of the trial step, and may return
    ``inf`` as soon as it knows ``F`` exceeds it.
    """
    lo, hi, t = 0.0, math.inf, 1.0
    slope = float(g @ d)
    if not slope < 0:
        return None
    best = None
    for _ in range(max_steps):
        xt = x + t * d
        level = f + c1 * t * slope
        ft, gt, _ = fun(xt, bound=level) if bounded else fun(xt)
        if not (math.isfinite(ft) and ft <= level):
            hi = t
        else:
            best = (t, xt, ft, gt)
            if float(gt @ d) < c2 * slope:
                lo = t
            else:
                return best
        t = 0.5 * (lo + hi) if math.isfinite(hi) else 2.0 * lo
        if math.isfinite(hi) and hi - lo <= 1e-14 * max(hi, 1.0):
            break
    return best          # an Armijo step without the curvature condition (at a kink), or None


def bfgs_max(fun, theta, max_iterations=200, tolerance=1e-7, stall=8, history=None, target=-math.inf,
             bounded=False):
    """Minimise a max-function by BFGS with a weak Wolfe line search (HIFOO's method, no gradient sampling).

    Parameters
    ----------
    fun : callable
        ``theta -> (F, gradient, active index)``; ``F = inf`` outside the domain.
    theta : ndarray
        Start, inside the domain.
    max_iterations : int
    tolerance : float
        Stop after ``stall`` iterations whose total decrease is below ``tolerance`` (absolute, in ``F``).
    target : float
        Stop as soon as ``F < target``.
    bounded : bool
        ``fun`` takes ``bound=`` (the line search's sufficient-decrease level) and may return ``inf``
        once it knows ``F`` exceeds it (:class:`MultiModelObjective`).

    Returns
    -------
    Optimisation
    """
    x = np.array(theta, dtype=float)
    f, g, _ = fun(x)
    history = [] if history is None else history
    if not math.isfinite(f):
        return Optimisation(x, f, history, "start outside the domain", 0)
    n = x.size
    H = np.eye(n) * min(1.0, 0.1 * max(np.linalg.norm(x), 1.0) / max(np.linalg.norm(g), 1e-300))
    recent = [f]
    reason = "iterations"
    it = 0
    for it in range(1, max_iterations + 1):
        d = -H @ g
        step = _weak_wolfe(fun, x, f, g, d, bounded=bounded)
        if step is None:
            H = np.eye(n) * min(1.0, 0.01 / max(np.linalg.norm(g), 1e-300))     # restart along -g
            step = _weak_wolfe(fun, x, f, g, -H @ g, bounded=bounded)
            if step is None:
                reason = "line search failed (a kink: no descent along the gradient of the active point)"
                break
        t, xn, fn, gn = step
        s, y = xn - x, gn - g
        sy = float(s @ y)
        if sy > 1e-12 * np.linalg.norm(s) * np.linalg.norm(y):
            rho = 1.0 / sy
            Hy = H @ y
            H = H - rho * (np.outer(s, Hy) + np.outer(Hy, s)) + (rho * rho * float(y @ Hy) + rho) * np.outer(s, s)
        x, f, g = xn, fn, gn
        history.append((it, f))
        recent.append(f)
        if len(recent) > stall and recent[-stall - 1] - f < tolerance:
            reason = "stalled"
            break
        if f < target:
            reason = "target reached"
            break
        if np.linalg.norm(g) <= 1e-12:
            reason = "stationary"
            break
    return Optimisation(x, f, history, reason, it)


#: Phase 1b aims at this fraction of the demand bound (inside it, so that phase 2 starts off its barrier).
DEMAND_TARGET = 0.98


def minimise_worst(objective, theta, max_iterations=200, stabilise_iterations=200, tolerance=1e-7):
    """Phase 1 (``max_i alpha_i + decay < 0``) where needed, phase 1b (every point's command peak below
    :data:`DEMAND_TARGET` times ``objective.demand``) where needed, then phase 2 (worst objective): an
    :class:`Optimisation` of phase 2 (``value`` inf when no stabilising point was found)."""
    history = []
    F, _, _ = objective(theta)
    if not math.isfinite(F):
        def stab(x, bound=math.inf):
            return objective(x, "stabilise", bound)
        # minimise the worst abscissa until it is safely below -decay (a margin of 10 % of the decay or 1e-3 1/s)
        x = np.array(theta, dtype=float)
        margin = max(0.1 * objective.decay, 1e-3)
        if not stab(x)[0] + margin < 0.0:
            x = bfgs_max(lambda z, bound=math.inf: _shifted(stab, z, margin, bound), x, stabilise_iterations,
                         tolerance=0.0, stall=30, target=0.0, bounded=True).theta
        theta = x
        F, _, _ = objective(theta)
        if not math.isfinite(F) and objective.demand is not None and stab(theta)[0] < 0.0:
            def within(z, bound=math.inf):
                return objective(z, "demand", bound)
            theta = bfgs_max(lambda z, bound=math.inf: _shifted(within, z, -math.log(DEMAND_TARGET), bound), theta,
                             stabilise_iterations, tolerance=0.0, stall=30, target=0.0, bounded=True).theta
            F, _, _ = objective(theta)
        if not math.isfinite(F):
            reason = "no stabilising controller found" if objective.demand is None else \
                "no stabilising controller within the demand bound found"
            return Optimisation(theta, math.inf, history, reason, 0)
    return bfgs_max(objective, theta, max_iterations, tolerance, history=history, bounded=True)



def _shifted(fun, x, margin, bound=math.inf):
    F, g, i = fun(x, bound - margin)
    return F + margin, g, i
