"""Ritz integrals: the matrices of the translating band.

With ``w(x, t) = sum_n phi_n(x) q_n(t)`` every term of the energies and of the
virtual work becomes a matrix of integrals of products of basis functions and
their derivatives (MODEL.md section 1):

=========  ====================================  ===========================
matrix     entry ``[m, n]``                      physics
=========  ====================================  ===========================
``M``      ``int phi_m phi_n``                   inertia, springs, dampers
``K0``     ``int phi_m' phi_n'``                 tension
``K2``     ``int phi_m'' phi_n''``               bending
``G``      ``int phi_m phi_n'``                  Coriolis (skew), followers
``K_ft``   ``int F(x) phi_m' phi_n'``            tension varying along x
=========  ====================================  ===========================

Row ``m`` is the test function, so ``K_f q`` gives ``int phi_m w_x``.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "integral",
    "mass_matrix",
    "slope_matrix",
    "curvature_matrix",
    "gyroscopic_matrix",
    "point_matrix",
    "load_matrix",
    "tension_profile_matrix",
]


def integral(basis, i, j, region=None, weight=None, splits=()):
    """``int_{x1}^{x2} weight(x) phi_m^(i)(x) phi_n^(j)(x) dx`` for all m, n.

    Parameters
    ----------
    basis : Basis
        The trial functions.
    i, j : int
        Derivative orders of the row and column functions.
    region : tuple of float, optional
        ``(x1, x2)`` [m]; the whole span if omitted.
    weight : callable, optional
        A piecewise-linear weight ``weight(x)``; 1 if omitted.
    splits : sequence of float
        Points where the weight has a kink or a jump [m].

    Returns
    -------
    ndarray, shape (size, size)
        Symmetrised when ``i == j``.
    """
    whole = region is None or (region[0] <= 0.0 and region[1] >= basis.span)
    if whole and weight is None:
        closed = basis.closed_form(i, j)
        if closed is not None:
            return closed
    x1, x2 = (0.0, basis.span) if region is None else region
    nodes, weights = basis.quadrature(x1, x2, splits)
    if weight is not None:
        weights = weights * weight(nodes)
    left = basis.evaluate(nodes, i)
    right = left if i == j else basis.evaluate(nodes, j)
    out = left.T @ (weights[:, None] * right)
    if i == j:
        out = 0.5 * (out + out.T)
    return out


def mass_matrix(basis, region=None):
    """``M = int phi phi^T`` over ``region`` (whole span by default) [m]."""
    return integral(basis, 0, 0, region)


def slope_matrix(basis, region=None):
    """``K0 = int phi' phi'^T`` [1/m]."""
    return integral(basis, 1, 1, region)


def curvature_matrix(basis, region=None):
    """``K2 = int phi'' phi''^T`` [1/m^3]."""
    return integral(basis, 2, 2, region)


def gyroscopic_matrix(basis):
    """``G = int phi phi'^T`` over the span, made exactly skew [-]."""
    g = integral(basis, 0, 1)
    return 0.5 * (g - g.T)


def point_matrix(basis, x, i=0, j=0):
    """``phi^(i)(x) phi^(j)(x)^T`` for a point load at ``x`` [m]."""
    left = basis.evaluate([x], i)[0]
    right = left if i == j else basis.evaluate([x], j)[0]
    return np.outer(left, right)


def load_matrix(basis, load, i=0, j=0):
    """The matrix of a unit load: point, region or whole span.

    Parameters
    ----------
    basis : Basis
        The trial functions.
    load : Load
        Supplies the position or region.
    i, j : int
        Derivative orders (0, 0 for springs, dampers and masses; 0, 1 for the
        lateral follower ``K_f``).
    """
    if load.is_point:
        return point_matrix(basis, load.at, i, j)
    return integral(basis, i, j, load.extent(basis.span))


def tension_profile_matrix(basis, load):
    """``K_ft = int F(x) phi' phi'^T`` for a unit in-line follower load.

    ``F(x)`` is the load accumulated between 0 and x: a step ``H(x - x_d)`` for a
    point load [-], ``clip(x - x1, 0, x2 - x1)`` for a load per metre [m].

    Returns
    -------
    matrix : ndarray
        ``K_ft`` for unit magnitude.
    total : float
        ``F(l)``, the total in-line load for unit magnitude [-] or [m].
    """
    x1, x2 = load.extent(basis.span)
    if load.is_point:
        return integral(basis, 1, 1, (x1, basis.span)), 1.0

    def accumulated(x):
        return np.clip(x - x1, 0.0, x2 - x1)

    return integral(basis, 1, 1, weight=accumulated, splits=(x1, x2)), x2 - x1
