"""Independent exact (Levy) reference for stationary rectangular Kirchhoff plates.

Used only by the test-suite; it imports nothing from :mod:`sawblade`.

Problem
-------
A plate ``0 <= x <= l`` (span), ``0 <= y <= b`` (width), thickness ``h``,
density ``rho``, Young's modulus ``E``, Poisson's ratio ``nu`` and flexural
rigidity ``D = E h^3 / (12 (1 - nu^2))`` carries a uniform in-plane tension
``N_x`` [N/m] (``N_y = N_xy = 0``).  It is simply supported on ``x = 0, l``
and free on ``y = 0, b``.  With ``w = sin(alpha x) Y(y) exp(i omega t)``,
``alpha = m pi / l``::

    D (Y'''' - 2 alpha^2 Y'' + alpha^4 Y) = Lambda Y,
    Lambda = rho h omega^2 - N_x alpha^2,

with, on ``y = 0, b`` (``M_y = 0`` and Kirchhoff shear ``V_y = 0``)::

    Y'' - nu alpha^2 Y = 0,        Y''' - (2 - nu) alpha^2 Y' = 0.

These are the natural conditions of the quadratic form (per unit ``l / 2``)::

    Lambda int Y^2 = D int [Y''^2 - 2 nu alpha^2 Y Y'' + 2 (1 - nu) alpha^2 Y'^2
                            + alpha^4 Y^2] dy,

whose integrand is ``>= (1 - |nu|) alpha^4 Y^2`` (the in-plane curvature
quadratic form is bounded below by ``(1 - |nu|)`` times its sum of squares,
and the twist term is non-negative), so every root obeys ``Lambda > 0`` and

    sigma := sqrt(Lambda / D) / alpha^2 >= sqrt(1 - |nu|).

Characteristic roots
--------------------
``Y = exp(lambda y)`` gives ``(lambda^2 - alpha^2)^2 = sigma^2 alpha^4``, i.e.
``lambda^2 = alpha^2 (1 + sigma)`` (always real, ``p = alpha P``,
``P = sqrt(1 + sigma)``) and ``lambda^2 = alpha^2 (1 - sigma)``:

* ``sigma < 1``: real pair, ``q = alpha Q``, ``Q = sqrt(1 - sigma)``;
* ``sigma = 1``: double root ``lambda = 0`` (the function pair ``1, y``);
* ``sigma > 1``: imaginary pair, ``q = i alpha B``, ``B = sqrt(sigma - 1)``.

The low "beam-like" and edge-like roots sit at or just below ``sigma = 1``.
In the variable ``sigma`` the problem depends only on ``mu = alpha b / 2``
and ``nu``; tension and ``D`` enter only through
``omega^2 = (D alpha^4 sigma^2 + N_x alpha^2) / (rho h)``.

Stable symmetric / antisymmetric split
--------------------------------------
About ``eta = y - b / 2`` (half-width ``c = b / 2``, ``mu = alpha c``) use

* symmetric:      ``Y = A cosh(p eta) + B cosh(q eta)``,
* antisymmetric:  ``Y = A sinh(p eta) + B sinh(q eta) / q``,

(``cosh(q eta)`` and ``sinh(q eta) / q`` are entire in ``q^2``, so the same
formulae hold through ``sigma = 1``; with ``q = i alpha B`` they become
``cos`` and ``sin / B``).  For ``f`` with ``f'' = lambda^2 f`` the two edge
conditions at ``eta = c`` read ``(lambda^2 - nu alpha^2) f(c) = 0`` and
``(lambda^2 - (2 - nu) alpha^2) f'(c) = 0``.  Using
``P^2 - nu = 1 - nu + sigma``, ``P^2 - (2 - nu) = -(1 - nu - sigma)``,
``Q^2 - nu = 1 - nu - sigma``, ``Q^2 - (2 - nu) = -(1 - nu + sigma)``,
the 2x2 determinants, divided by the positive factor ``alpha^5 cosh(P mu)``
(and also ``cosh(Q mu)`` when ``sigma < 1``), are, with ``a = (1-nu-sigma)^2``,
``s = (1-nu+sigma)^2``, ``t = tanh(P mu)``::

    sigma <= 1:  F_sym  = a P t - s Q tanh(Q mu)
                 F_anti = a P tanh(Q mu) / Q - s t
    sigma >  1:  F_sym  = a P t cos(B mu) + s B sin(B mu)
                 F_anti = a P sin(B mu) / B - s t cos(B mu)

Both branches agree at ``sigma = 1``; nothing overflows for any width.  The
trivial zero at ``sigma = 0`` (``p = q``: the two functions coincide) lies
below the bound ``sigma >= sqrt(1 - |nu|)`` and is never scanned.

Roots are bracketed on a dense grid (uniform and geometric in ``Q`` below
``sigma = 1``; uniform and geometric in the phase ``B mu`` above) and refined
with :func:`scipy.optimize.brentq` to ``~1e-15`` relative in ``sigma``.
For ``count`` modes a frequency cap is doubled until at least ``count``
modes lie below it; for every ``m`` whose lower bound
``omega_lb^2 = (D alpha^4 (1 - |nu|) + N_x alpha^2) / (rho h)`` is below the
cap, all roots below the cap are found, so the lowest ``count`` overall are
certainly included.
"""

from __future__ import annotations

import math
import numpy as np
from scipy.optimize import brentq

SYMMETRIC = "symmetric"
ANTISYMMETRIC = "antisymmetric"
PARITIES = (SYMMETRIC, ANTISYMMETRIC)


class LevyMode(tuple):
    """One Levy mode, a 4-tuple ``(omega, m, parity, index)``: ``omega``
    [rad/s], ``m`` half-waves along ``x``, ``parity`` about ``y = b/2``
    (``"symmetric"`` / ``"antisymmetric"``), ``index`` the 1-based root
    number within ``(m, parity)``.  The dimensionless root is ``.sigma``
    (``omega^2 = (D alpha^4 sigma^2 + N_x alpha^2) / (rho h)``)."""

    def __new__(cls, omega, m, parity, index, sigma):
        self = super().__new__(cls, (float(omega), int(m), str(parity),
                                     int(index)))
        self.sigma = float(sigma)
        return self

    omega = property(lambda self: self[0])
    m = property(lambda self: self[1])
    parity = property(lambda self: self[2])
    index = property(lambda self: self[3])

    def __repr__(self):
        return (f"LevyMode(omega={self[0]!r}, m={self[1]}, parity={self[2]!r}, "
                f"index={self[3]}, sigma={self.sigma!r})")


def _tanhc(x):
    """tanh(x) / x, accurate near 0 (x >= 0)."""
    x = np.asarray(x, dtype=float)
    small = x < 1e-4
    xs = np.where(small, 1.0, x)
    x2 = x * x
    return np.where(small, 1.0 - x2 / 3.0 + 2.0 * x2 * x2 / 15.0, np.tanh(xs) / xs)


def characteristic(sigma, mu, nu, parity):
    """Scaled 2x2 free-edge determinant for one parity (vectorised in sigma).

    ``mu = alpha b / 2``.  Zeros in ``sigma`` are the Levy eigenvalues; the
    scaling factors are positive, so signs (and zeros) are those of the true
    determinant.
    """
    sig = np.asarray(sigma, dtype=float)
    P = np.sqrt(1.0 + sig)
    t = np.tanh(P * mu)
    a = (1.0 - nu - sig) ** 2
    s = (1.0 - nu + sig) ** 2
    low = sig <= 1.0
    Q = np.sqrt(np.where(low, 1.0 - sig, 0.0))
    B = np.sqrt(np.where(low, 0.0, sig - 1.0))
    th = B * mu
    if parity == SYMMETRIC:
        f_low = a * P * t - s * Q * np.tanh(Q * mu)
        f_high = a * P * t * np.cos(th) + s * B * np.sin(th)
    elif parity == ANTISYMMETRIC:
        f_low = a * P * mu * _tanhc(Q * mu) - s * t
        f_high = a * P * mu * np.sinc(th / np.pi) - s * t * np.cos(th)
    else:
        raise ValueError(f"unknown parity {parity!r}")
    out = np.where(low, f_low, f_high)
    return out if out.ndim else float(out)


def _sigma_grid(mu, sigma_lo, sigma_hi):
    """Dense bracketing grid on [sigma_lo, sigma_hi] (includes sigma = 1)."""
    pts = [np.array([sigma_lo, sigma_hi])]
    if sigma_lo < 1.0:
        q_hi = math.sqrt(1.0 - sigma_lo)
        q = np.concatenate([np.linspace(0.0, q_hi, 257),
                            np.geomspace(1e-7, q_hi, 400)])
        pts.append(1.0 - q * q)
    if sigma_hi > 1.0:
        th_hi = math.sqrt(sigma_hi - 1.0) * mu
        n = max(int(math.ceil(th_hi / (math.pi / 48))), 2)
        th = np.concatenate([np.linspace(0.0, th_hi, n + 1),
                             np.geomspace(1e-7, max(th_hi, 2e-7), 400)])
        b = th / mu
        pts.append(1.0 + b * b)
        # geometric in sigma too (narrow plates: roots at small phase)
        pts.append(np.geomspace(max(sigma_lo, 1e-12), sigma_hi, 400))
    g = np.unique(np.concatenate(pts))
    return g[(g >= sigma_lo) & (g <= sigma_hi)]


def sigma_roots(mu, nu, parity, sigma_max):
    """All roots ``sigma`` in ``[sqrt(1-|nu|), sigma_max]`` for one parity."""
    if not -1.0 < nu < 1.0:
        raise ValueError("poisson_ratio must lie in (-1, 1)")
    sigma_lo = 0.999 * math.sqrt(1.0 - abs(nu))
    if sigma_max <= sigma_lo:
        return np.empty(0)
    x = _sigma_grid(mu, sigma_lo, sigma_max)
    f = characteristic(x, mu, nu, parity)

    def fun(s):
        return characteristic(s, mu, nu, parity)

    roots = [x[i] for i in np.flatnonzero(f == 0.0)]
    for i in np.flatnonzero(f[:-1] * f[1:] < 0.0):
        roots.append(brentq(fun, x[i], x[i + 1], xtol=1e-300,
                            rtol=4 * np.finfo(float).eps, maxiter=400))
    return np.sort(np.asarray(roots, dtype=float))


def _plate(span, width, thickness, youngs_modulus, density, poisson_ratio,
           tension_per_width):
    for name, v in (("span", span), ("width", width), ("thickness", thickness),
                    ("youngs_modulus", youngs_modulus), ("density", density)):
        if not v > 0:
            raise ValueError(f"{name} must be positive")
    D = youngs_modulus * thickness ** 3 / (12.0 * (1.0 - poisson_ratio ** 2))
    return D, density * thickness, float(tension_per_width)


def _omega(D, rhoh, N, alpha, sigma):
    w2 = (D * alpha ** 4 * sigma ** 2 + N * alpha ** 2) / rhoh
    if np.any(w2 <= 0):
        raise ValueError("plate is buckled (omega^2 <= 0) under this compression")
    return np.sqrt(w2)


def levy_modes(span, width, thickness, youngs_modulus=200e9, density=7850.0,
               poisson_ratio=0.3, tension_per_width=0.0, count=6, m_max=None):
    """Lowest ``count`` Levy modes (SS at x = 0, l; free at y = 0, b).

    Returns a list of :class:`LevyMode` (each unpacks as
    ``(omega, m, parity, index)``) sorted by ``omega`` [rad/s].  ``m_max``
    optionally restricts ``m = 1 .. m_max``.
    """
    count = int(count)
    if count < 1:
        return []
    nu = float(poisson_ratio)
    D, rhoh, N = _plate(span, width, thickness, youngs_modulus, density, nu,
                        tension_per_width)
    c_nu = 1.0 - abs(nu)

    def alpha(m):
        return m * math.pi / span

    def omega_lb2(m):
        a = alpha(m)
        return (D * a ** 4 * c_nu + N * a * a) / rhoh

    # lower bound is increasing in m once 2 D c_nu alpha^2 + N > 0
    m_mono = 1
    while 2.0 * D * c_nu * alpha(m_mono) ** 2 + N <= 0:
        m_mono += 1

    cap = float(_omega(D, rhoh, N, alpha(1), 2.0))
    cache = {}
    while True:
        modes = []
        m = 1
        while m_max is None or m <= m_max:
            if m >= m_mono and omega_lb2(m) > cap * cap:
                break
            a = alpha(m)
            smax2 = (rhoh * cap * cap - N * a * a) / (D * a ** 4)
            if smax2 > 0:
                smax = math.sqrt(smax2)
                mu = a * width / 2.0
                for parity in PARITIES:
                    key = (m, parity)
                    if key not in cache or cache[key][0] < smax:
                        # scan beyond (cap doubling ~ sigma x 4) for reuse
                        cache[key] = (smax * 4.5,
                                      sigma_roots(mu, nu, parity, smax * 4.5))
                    sig = cache[key][1]
                    sig = sig[sig <= smax]
                    for j, s in enumerate(sig):
                        modes.append(LevyMode(float(_omega(D, rhoh, N, a, s)),
                                              m, parity, j + 1, float(s)))
            m += 1
        if len(modes) >= count:
            modes.sort(key=lambda md: (md.omega, md.m, md.parity))
            return modes[:count]
        cap *= 2.0


def levy_frequencies(span, width, thickness, youngs_modulus=200e9,
                     density=7850.0, poisson_ratio=0.3, tension_per_width=0.0,
                     count=6, m_max=None):
    """Sorted array of the lowest ``count`` natural frequencies [rad/s]."""
    modes = levy_modes(span, width, thickness, youngs_modulus, density,
                       poisson_ratio, tension_per_width, count, m_max)
    return np.array([md.omega for md in modes])


def frequency_parameter(omega, span, thickness, youngs_modulus=200e9,
                        density=7850.0, poisson_ratio=0.3):
    """Leissa's ``lambda = omega l^2 sqrt(rho h / D)`` (l = span)."""
    D = youngs_modulus * thickness ** 3 / (12.0 * (1.0 - poisson_ratio ** 2))
    return np.asarray(omega) * span ** 2 * math.sqrt(density * thickness / D)


def mode_shape_y(sigma, mu, nu, parity, eta):
    """Mode shape ``Y(eta)`` for root ``sigma``, normalised to ``max |Y| = 1``.

    ``eta = alpha (y - b/2)`` (dimensionless, ``-mu <= eta <= mu``) and
    ``mu = alpha b / 2``; the coefficients are the null vector of the 2x2
    edge matrix at ``eta = mu`` (columns scaled before the SVD).
    """
    eta = np.asarray(eta, dtype=float)
    P = math.sqrt(1.0 + sigma)
    L2 = 1.0 - sigma                       # (q / alpha)^2, either sign
    k = math.sqrt(abs(L2))
    if parity == SYMMETRIC:
        def f1(e): return np.cosh(P * e)
        def d1(e): return P * np.sinh(P * e)
        if L2 >= 0:
            def f2(e): return np.cosh(k * e)
            def d2(e): return k * np.sinh(k * e)
        else:
            def f2(e): return np.cos(k * e)
            def d2(e): return -k * np.sin(k * e)
    elif parity == ANTISYMMETRIC:
        def f1(e): return np.sinh(P * e)
        def d1(e): return P * np.cosh(P * e)
        if L2 >= 0:
            def f2(e): return e * _tanhc(k * np.abs(e)) * np.cosh(k * e)
            def d2(e): return np.cosh(k * e)
        else:
            def f2(e): return e * np.sinc(k * e / np.pi)
            def d2(e): return np.cos(k * e)
    else:
        raise ValueError(f"unknown parity {parity!r}")
    A = np.array([[(P * P - nu) * f1(mu), (L2 - nu) * f2(mu)],
                  [(P * P - (2.0 - nu)) * d1(mu), (L2 - (2.0 - nu)) * d2(mu)]])
    scale = np.max(np.abs(A), axis=0)
    scale[scale == 0] = 1.0                # a function satisfying both alone
    coef = np.linalg.svd(A / scale)[2][-1] / scale
    y = coef[0] * f1(eta) + coef[1] * f2(eta)
    return y / y.flat[np.argmax(np.abs(y))]
