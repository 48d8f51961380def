"""Thesis appendix C: nu-gap, gap and robust stability on the two-cart benchmark.

Physics. Two carts of masses m1 and m2 [kg] on a frictionless track are joined
by a spring of stiffness k [N/m]; a force u [N] acts on cart 1 and the
position x2 [m] of cart 2 is measured (Wie and Bernstein's benchmark, J.
Guidance Control Dyn. 15 (1992) 1057-1059; nominal m1 = m2 = k = 1). With the
state (x1, x2, x1', x2'),

    m1 x1'' = -k (x1 - x2) + u,    m2 x2'' = k (x1 - x2),

    G(s) = x2 / u = k / (s^2 (m1 m2 s^2 + k (m1 + m2))):

a rigid-body double integrator and an undamped mode at
sqrt(k (m1 + m2) / (m1 m2)) rad/s (sqrt(2) nominally), with no zeros; the
sensor and actuator are not collocated, so the mode's phase adds to the rigid
body's and a controller must stabilise it actively.

The thesis text available lists the appendix's tables (C.1: delta_nu for the
two-cart system, Example I; C.2: b(G_i, K_j), Example I; C.3, C.4: Example II;
C.5: delta_nu, Example III) but not their contents, so the examples are
chosen here:

* Example I: the spring stiffness k in {0.5, 0.75, 1, 1.25, 1.5, 2} (the
  benchmark's range), m1 = m2 = 1;
* Example II: the mass of the measured cart m2 in {0.8, 0.9, 1, 1.1, 1.2},
  m1 = k = 1;
* Example III: both, the corners of the +-10 % box in (k, m2) and the
  nominal plant, m1 = 1.

The controllers. For each plant G_j, K_j is the Glover-McFarlane loop-shaping
controller ``sawblade.loopshape(G_j, W1=1)`` (gamma = 1.1 gamma_min). No
low-frequency boost is needed -- the plant's double integrator already gives
infinite gain at low frequency, and a lag or integral weight would make a
triple integrator -- and the unit weight maximises b(G_j, K_j) (here 0.18 to
0.30; with W1 = 0.3, 0.1 or (s + 0.3) / (s + 0.03), b(G_j, K_j) is smaller),
which is what the robust stability test below needs. Every controller is for
negative feedback u = -K y.

What is reported, for each example (rows i, columns j):

* ``nugap[i][j]`` = delta_nu(G_i, G_j) (:func:`sawblade.nugap`), taken as the
  larger of the two orders: the nu-gap is symmetric, and on these undamped
  plants ``sawblade.nugap`` in one order can miss the sharp peak of the
  chordal distance next to an undamped pole by a few 1e-4 (reported as
  ``nugap_asymmetry``);
* ``gap[i][j]`` = delta_g(G_i, G_j) (:func:`sawblade.gap`);
* ``margin[i][j]`` = b(G_i, K_j) (:func:`sawblade.stability_margin`, 0 where
  K_j does not stabilise G_i) and ``stable[i][j]`` from the closed-loop poles
  (computed here from the state-space matrices);
* ``predicted[i][j]``: the nu-gap test delta_nu(G_i, G_j) < b(G_j, K_j), which
  guarantees that K_j stabilises G_i (sufficient, not necessary), and
  ``predicted_by_gap[i][j]``: the same with the gap (weaker, since
  delta_nu <= delta_g);
* ``margin_bound[i][j]``: Vinnicombe's bound on the margin left,
  sin(arcsin b(G_j, K_j) - arcsin delta_nu(G_i, G_j)), where predicted (else 0).

Every predicted pair is checked to be stable by its poles, with
b(G_i, K_j) >= margin_bound[i][j]; ``main`` raises ``AssertionError`` otherwise.
"""

from __future__ import annotations

import itertools
import time

import control as ct
import numpy as np

import sawblade as sb

#: the plants of each example: (label, k [N/m], m1 [kg], m2 [kg])
EXAMPLES = {
    "I": [(f"k={k:g}", k, 1.0, 1.0) for k in (0.5, 0.75, 1.0, 1.25, 1.5, 2.0)],
    "II": [(f"m2={m:g}", 1.0, 1.0, m) for m in (0.8, 0.9, 1.0, 1.1, 1.2)],
    "III": [(f"k={k:g},m2={m:g}", k, 1.0, m) for k, m in ((1.0, 1.0), (0.9, 0.9), (0.9, 1.1), (1.1, 0.9),
                                                          (1.1, 1.1))],
}

TITLES = {
    "I": "Example I: spring stiffness k varied (m1 = m2 = 1)",
    "II": "Example II: mass of the measured cart m2 varied (m1 = k = 1)",
    "III": "Example III: k and m2 varied together (+-10 % box, m1 = 1)",
}


def two_carts(k=1.0, m1=1.0, m2=1.0):
    """The two-cart plant from the force on cart 1 [N] to the position of cart 2 [m].

    State ``(x1, x2, x1', x2')`` [m, m, m/s, m/s].
    """
    A = np.array([[0.0, 0.0, 1.0, 0.0],
                  [0.0, 0.0, 0.0, 1.0],
                  [-k / m1, k / m1, 0.0, 0.0],
                  [k / m2, -k / m2, 0.0, 0.0]])
    B = np.array([[0.0], [0.0], [1.0 / m1], [0.0]])
    C = np.array([[0.0, 1.0, 0.0, 0.0]])
    return ct.ss(A, B, C, np.zeros((1, 1)))


def closed_loop_poles(G, K):
    """Poles of the loop of ``G`` with ``u = -K y`` (``G`` strictly proper)."""
    A, B, C = (np.asarray(M, dtype=float) for M in (G.A, G.B, G.C))
    Ak, Bk, Ck, Dk = (np.asarray(M, dtype=float) for M in (K.A, K.B, K.C, K.D))
    Acl = np.block([[A - B @ Dk @ C, -B @ Ck], [Bk @ C, Ak]])
    return np.linalg.eigvals(Acl)


def _table(title, labels, values, fmt):
    width = max(9, max(len(s) for s in labels) + 1)
    lines = [title, " " * width + "".join(f"{s:>{width}}" for s in labels)]
    for label, row in zip(labels, values):
        lines.append(f"{label:>{width}}" + "".join(f"{fmt(v):>{width}}" for v in row))
    return "\n".join(lines)


def analyse(plants, tol=1e-8):
    """Every table of one example; ``plants`` is a list of ``(label, k, m1, m2)``."""
    labels = [p[0] for p in plants]
    G = [two_carts(k, m1, m2) for _, k, m1, m2 in plants]
    n = len(G)
    K = [sb.loopshape(Gj, 1.0).K for Gj in G]
    nu, gap = np.zeros((n, n)), np.zeros((n, n))
    asym = 0.0
    for i, j in itertools.combinations(range(n), 2):
        a, b = sb.nugap(G[i], G[j]), sb.nugap(G[j], G[i])
        asym = max(asym, abs(a - b))
        nu[i, j] = nu[j, i] = max(a, b)
        gap[i, j] = gap[j, i] = sb.gap(G[i], G[j], tol=tol)
    margin = np.array([[sb.stability_margin(G[i], K[j]) for j in range(n)] for i in range(n)])
    growth = np.array([[float(np.max(closed_loop_poles(G[i], K[j]).real)) for j in range(n)] for i in range(n)])
    stable = growth < 0
    b_design = np.diag(margin)
    predicted = nu < b_design[None, :]
    predicted_by_gap = gap < b_design[None, :]
    # Vinnicombe: arcsin b(G_i, K_j) >= arcsin b(G_j, K_j) - arcsin delta_nu(G_i, G_j)
    bound = np.where(predicted, np.sin(np.arcsin(b_design[None, :]) - np.arcsin(nu)), 0.0)
    # the guarantee, checked
    assert np.all(stable[predicted]), "a pair the nu-gap test predicts stable is not"
    assert np.all(margin[predicted] >= bound[predicted] - 1e-6), "a margin is below Vinnicombe's bound"
    assert np.all((margin > 0) == stable), "b(G_i, K_j) and the closed-loop poles disagree"
    tolist = lambda a: [[(bool(x) if a.dtype == bool else float(x)) for x in row] for row in a]  # noqa: E731
    return {
        "labels": labels,
        "parameters": [{"k": k, "m1": m1, "m2": m2} for _, k, m1, m2 in plants],
        "nugap": tolist(nu), "gap": tolist(gap), "margin": tolist(margin), "stable": tolist(stable),
        "predicted": tolist(predicted), "predicted_by_gap": tolist(predicted_by_gap),
        "margin_bound": tolist(bound), "growth_rate": tolist(growth),
        "design_margin": [float(x) for x in b_design],
        "controller_order": [int(Kj.nstates) for Kj in K],
        "nugap_asymmetry": float(asym),
    }


def report(name, r):
    """The tables of one example as text."""
    labels = r["labels"]
    f3 = lambda v: f"{v:.4f}"  # noqa: E731
    mark = [[("S" if s else "U") + ("*" if p else "") for s, p in zip(srow, prow)]
            for srow, prow in zip(r["stable"], r["predicted"])]
    parts = [
        TITLES[name],
        _table("delta_nu(G_i, G_j)", labels, r["nugap"], f3),
        _table("delta_g(G_i, G_j)", labels, r["gap"], f3),
        _table("b(G_i, K_j)  (rows: plant G_i; columns: controller K_j designed for G_j)", labels,
               r["margin"], f3),
        _table("closed loop of G_i with K_j: S stable, U unstable; * predicted by delta_nu(G_i, G_j) < "
               "b(G_j, K_j)", labels, mark, str),
        f"predicted stable: {sum(map(sum, r['predicted']))} of {len(labels) ** 2} pairs "
        f"(by the gap: {sum(map(sum, r['predicted_by_gap']))}); actually stable: "
        f"{sum(map(sum, r['stable']))}; nu-gap asymmetry of sawblade.nugap: {r['nugap_asymmetry']:.2g}",
    ]
    return "\n\n".join(parts)


def main(examples=("I", "II", "III"), tol=1e-8):
    """Compute and print the tables of appendix C.

    Parameters
    ----------
    examples : sequence of {"I", "II", "III"}
        Which examples to run.
    tol : float
        Relative accuracy of the gap (:func:`sawblade.gap`).

    Returns
    -------
    dict
        Under each example's name, a dict with ``labels``, ``parameters``
        (``k`` [N/m], ``m1``, ``m2`` [kg]), the square tables (lists of rows;
        row ``i`` is the plant G_i, column ``j`` the plant G_j or its controller
        K_j) ``nugap``, ``gap``, ``margin`` (b(G_i, K_j)), ``stable``,
        ``predicted``, ``predicted_by_gap``, ``margin_bound``, ``growth_rate``
        (largest real part of the closed-loop poles [1/s]), and
        ``design_margin`` (b(G_j, K_j)), ``controller_order``,
        ``nugap_asymmetry``, ``seconds``.
    """
    out = {}
    for name in examples:
        start = time.perf_counter()
        r = analyse(EXAMPLES[name], tol=tol)
        r["seconds"] = time.perf_counter() - start
        out[name] = r
        print(report(name, r))
        print(f"({r['seconds']:.1f} s)\n")
    return out


if __name__ == "__main__":
    sb.limit_blas_threads()  # one BLAS thread (SAWBLADE_BLAS_THREADS), as the sawblade command
    main()
