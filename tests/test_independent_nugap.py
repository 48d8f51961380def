"""The nu-gap and b(P, K) of the rig's plants, recomputed by routes that share nothing with sawblade's.

* Frequency responses: own eigendecomposition for the dense sweeps (modal sums), and at the maxima a
  direct solve of ``(j w I - A) x = b`` on the balanced matrix, refined with long-double residuals.
  (python-control's response, SLICOT TB05AD on the unbalanced matrix, is off by ~1e-7 here.)
* The chordal distance from its SISO formula on a dense grid through every pole and zero, each of the
  highest local maxima polished by a bounded scalar search.
* The winding-number condition from the unwrapped phase of ``g(j w) = 1 + conj(P2(j w)) P1(j w)``
  (the grid refined until no step turns by more than 0.2 rad), the right-half-plane poles counted
  from eigenvalues: ``wno g + eta(P1) - eta(P2) - eta0(P2) = 0`` with ``wno g`` minus the counter-clockwise
  turns along the upward axis.
* ``b(P, K)`` by SLICOT AB13DD on a realisation of ``[y; u]`` from ``[w1; w2]`` in
  ``y = P (u + w2) + w1, u = -K y`` built here, its stability from the loop's eigenvalues.
"""

from __future__ import annotations

import tomllib
import warnings
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
import scipy.optimize

import sawblade as sb
from sawblade.closedloop.evaluator import ClosedLoopEvaluator
from sawblade.plant import plant
from sawblade.studies import design

slycot = pytest.importorskip("slycot")

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


class _Response:
    """SISO ``C (sI - A)^-1 B + D``: modal sums for sweeps, refined direct solves where it matters."""

    def __init__(self, A, B, C, D):
        A, B, C = (np.asarray(x, dtype=float) for x in (A, B, C))
        self.D = float(np.asarray(D)[0, 0])
        t = scipy.linalg.matrix_balance(A, permute=False, separate=True)[1][0]   # powers of 2: exact
        self.A, self.b, self.c = A / t[:, None] * t[None, :], B[:, 0] / t, C[0] * t
        lam, V = scipy.linalg.eig(self.A)
        self.poles, self.residues = lam, (self.c @ V) * np.linalg.solve(V, self.b.astype(complex))

    def __call__(self, w):
        return (1.0 / (1j * np.asarray(w)[:, None] - self.poles[None])) @ self.residues + self.D

    def exact(self, w):
        n, out = self.A.shape[0], []
        Al, bl = self.A.astype(np.longdouble), self.b.astype(np.clongdouble)
        for wk in np.atleast_1d(w):
            lu = scipy.linalg.lu_factor(1j * wk * np.eye(n) - self.A)
            x = scipy.linalg.lu_solve(lu, self.b.astype(complex)).astype(np.clongdouble)
            Ml = 1j * np.longdouble(wk) * np.eye(n, dtype=np.clongdouble) - Al
            for _ in range(3):
                x = x + scipy.linalg.lu_solve(lu, (bl - Ml @ x).astype(complex))
            out.append(complex(self.c.astype(np.clongdouble) @ x) + self.D)
        return np.array(out)


def _grid(*responses):
    """A log grid plus fine local grids (+-30 half-bandwidths) at every pole's and zero's frequency."""
    features = np.concatenate([r.poles for r in responses])
    g = [np.logspace(-2, np.log10(100 * np.max(np.abs(features))), 8000)]
    t = np.concatenate([-np.geomspace(1e-3, 30, 60)[::-1], [0.0], np.geomspace(1e-3, 30, 60)])
    for f in features:
        g.append(abs(f.imag) + max(abs(f.real), 1e-9 * abs(f)) * t)
    g = np.concatenate(g)
    return np.unique(g[g > 0])


def _maximum(f, exact, grid, top=6):
    """``sup f`` over the grid, polished around the highest local maxima, confirmed on ``exact``."""
    v = f(grid)
    peaks = np.where((v[1:-1] >= v[:-2]) & (v[1:-1] >= v[2:]))[0] + 1
    best, where = float(v.max()), float(grid[np.argmax(v)])
    for i in peaks[np.argsort(-v[peaks])][:top]:
        r = scipy.optimize.minimize_scalar(lambda x: -f(np.array([x]))[0], bounds=(grid[i - 1], grid[i + 1]),
                                           method="bounded", options={"xatol": 1e-12 * grid[i]})
        if -r.fun > best:
            best, where = float(-r.fun), float(r.x)
    return float(exact(np.array([where]))[0]), where


def _kappa(a, b):
    return np.abs(b - a) / np.sqrt((1 + np.abs(a) ** 2) * (1 + np.abs(b) ** 2))


def _rhp(A):
    lam = np.linalg.eigvals(A)
    return int(np.count_nonzero(lam.real > 1e-10 * np.max(np.abs(lam))))


def _winding_holds(R1, R2, A1, A2, grid):
    w = np.concatenate([[0.0], grid, [1e12]])
    g = 1 + np.conj(R2(w)) * R1(w)
    for _ in range(30):
        steps = np.angle(g[1:] / g[:-1])
        bad = np.where(np.abs(steps) > 0.2)[0]
        if not bad.size:
            break
        mid = 0.5 * (w[bad] + w[bad + 1])
        w, g = np.insert(w, bad + 1, mid), np.insert(g, bad + 1, 1 + np.conj(R2(mid)) * R1(mid))
    turns = 2 * np.sum(np.angle(g[1:] / g[:-1])) / (2 * np.pi)     # -inf..0 mirrors 0..inf
    assert abs(turns - round(turns)) < 1e-6 and np.min(np.abs(g)) > 1e-3
    return round(-turns) + _rhp(A1) - _rhp(A2) == 0      # no imaginary-axis poles here (damped, speed > 0)


def _nugap(P1, P2):
    R1, R2 = _Response(P1.A, P1.B, P1.C, P1.D), _Response(P2.A, P2.B, P2.C, P2.D)
    grid = _grid(R1, R2)
    gap, _ = _maximum(lambda w: _kappa(R1(w), R2(w)), lambda w: _kappa(R1.exact(w), R2.exact(w)), grid)
    return gap if _winding_holds(R1, R2, P1.A, P2.A, grid) else 1.0


def _loop(P, K):
    """``(A, B, C, D)`` of ``[w1; w2] -> [y; u]``, ``y = P (u + w2) + w1``, ``u = -K y`` (``P`` strictly proper)."""
    Ap, Bp, Cp = (np.asarray(x, dtype=float) for x in (P.A, P.B, P.C))
    Ak, Bk, Ck, Dk = (np.asarray(x, dtype=float) for x in (K.A, K.B, K.C, K.D))
    nk = Ak.shape[0]
    A = np.block([[Ap - Bp @ Dk @ Cp, -Bp @ Ck], [Bk @ Cp, Ak]])
    B = np.block([[-Bp @ Dk, Bp], [Bk, np.zeros((nk, 1))]])
    C = np.block([[Cp, np.zeros((1, nk))], [-Dk @ Cp, -Ck]])
    D = np.block([[np.eye(1), np.zeros((1, 1))], [-Dk, np.zeros((1, 1))]])
    return A, B, C, D


def _margin(P, K):
    A, B, C, D = _loop(P, K)
    if np.max(np.linalg.eigvals(A).real) >= 0:
        return 0.0
    n = A.shape[0]
    peak, _ = slycot.ab13dd("C", "I", "S", "D", n, 2, 2, A, np.eye(n), B, C, D, tol=1e-12)
    return 1.0 / max(float(peak), 1.0)


@pytest.fixture(scope="module")
def rig():
    data = tomllib.loads((EXAMPLES / "narrow_rig_control.toml").read_text())
    data["discretisation"]["terms"] = 10
    for key in ("analysis", "controller"):
        data.pop(key)
    data["controller"] = {"kind": "rate", "gain": 2e-4, "rolloff": 5000.0}
    study = sb.parse_study(data, source="rig")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sb.SawbladeWarning)
        K = design(study).controller
    return study, K


#: (speed [m/s], eta): close and far plants, stable and past divergence (fixed wheels above ~33 m/s)
POINTS = [(39.999, 1.0), (38.0, 1.0), (20.0, 1.0), (20.0, 0.0), (38.0, 0.0), (42.0, 0.0)]


def test_nugap_agrees_with_an_independent_sweep_and_winding_number(rig):
    study, _ = rig
    P0 = plant(study.model())
    conditions = set()
    for speed, eta in POINTS:
        P = plant(study.model(), speed=speed, eta=eta)
        mine = _nugap(P0, P)
        conditions.add((mine == 1.0, _rhp(P.A)))
        assert sb.nugap(P0, P) == pytest.approx(mine, rel=1e-9, abs=1e-12), (speed, eta)
        assert sb.nugap(P, P0) == pytest.approx(mine, rel=1e-9, abs=1e-12), (speed, eta)
    # both outcomes of the winding-number condition, with and without right-half-plane poles, are exercised
    assert (False, 0) in conditions and any(rhp > 0 for _, rhp in conditions) and (True, 0) not in conditions


def test_stability_margin_agrees_with_ab13dd_and_the_nugap_ball_holds(rig):
    study, K = rig
    P0 = plant(study.model())
    b0 = _margin(P0, K)
    assert b0 > 0.01
    evaluator = ClosedLoopEvaluator(study, {"K": K})
    for speed, eta in POINTS:
        P = plant(study.model(), speed=speed, eta=eta)
        mine = _margin(P, K)
        assert sb.stability_margin(P, K) == pytest.approx(mine, rel=1e-8, abs=1e-14), (speed, eta)
        point = evaluator.evaluate({"speed": speed, "eta": eta})
        assert point["stability_margin"][0] == pytest.approx(mine, rel=1e-8, abs=1e-14), (speed, eta)
        if point["nugap"] < b0:      # Vinnicombe: inside the ball of the design plant, K stabilises P
            assert np.max(np.linalg.eigvals(_loop(P, K)[0]).real) < 0
    near = plant(study.model(), speed=POINTS[0][0])
    assert sb.nugap(P0, near) < b0       # the ball is not empty: the test above checked a point inside it
