"""Independent exact reference solutions for axially moving strings and beams.

Used only by the test-suite; it imports nothing from :mod:`sawblade`.

Model
-----
A band of mass per length ``rhoA`` and bending stiffness ``EI`` (0 for a
string) travels in +x at speed ``c`` over ``0 <= x <= l`` and is simply
supported at both ends (``W = 0``; for a beam also ``W'' = 0``).  With
``w(x, t) = W(x) exp(lam t)`` the equation of motion of a piece carrying
distributed spring ``k_s`` [N/m^2], damper ``k_d`` [N s/m^2], stationary mass
``m`` [kg/m] and lateral follower ``k_f`` [N/m] is::

    rhoA (w_tt + 2 c w_xt + c^2 w_xx) - (R(x) w_x)_x + EI w_xxxx
        + k_s w + k_d w_t + m w_tt + k_f w_x = 0

so that in a piece with constant tension ``W = sum_j a_j exp(k_j x)`` with::

    EI k^4 + (rhoA c^2 - R) k^2 + (2 rhoA c lam + k_f) k
        + (rhoA + m) lam^2 + k_d lam + k_s = 0

Point loads at ``x_d`` (``Z = k_s + k_d lam + m lam^2``, lateral follower
``k_f`` [N]) give, by integrating the equation across ``x_d``:

* string: ``W`` continuous and
  ``(R+ - rhoA c^2) W'+ - (R- - rhoA c^2) W'- = Z W + k_f (W'- + W'+) / 2``;
* beam: ``W, W', W''`` continuous and
  ``EI (W'''+ - W'''-) = (R+ - R-) W' - Z W - k_f W'``.

Tension: ``R(x) = R0 + eta rhoA c^2 - xi F_total + F(x)`` with ``F(x)`` the
in-line follower load accumulated over ``[0, x]``.  A follower acts with its
``"lateral"`` component (the ``k_f w_x`` term), its ``"inline"`` component
(the tension change) or ``"both"``.

Two independent routes are provided:

* :func:`characteristic_determinant` / :func:`refine_eigenvalue`: a
  travelling-wave (exponential) basis in each constant-tension piece, with
  each exponential referenced to the end of its piece where it is largest
  (so nothing overflows), interface rows scaled by a wavenumber scale, and
  the per-piece Vandermonde factor divided out (no spurious zeros at
  coalescing wavenumbers).  A piece whose tension varies linearly (a
  distributed in-line follower) is handled by exact power series on short
  sub-intervals (the coefficients are polynomial in ``x``).
* :func:`collocation_eigenvalues`: Chebyshev collocation per piece in
  integrated form (unknowns: nodal values of the highest derivative plus
  the end values of the lower ones, so no ill-conditioned ``D^4``), coupled
  by the same interface conditions; the quadratic eigenvalue problem is
  solved by QZ on a companion linearisation, then each eigenvalue is
  polished by Newton's method and checked on a finer grid.

:func:`exact_eigenvalues` takes converged collocation eigenvalues as guesses
and refines each on the determinant.

Note: for a string, the point follower acts on the arithmetic mean of the
one-sided slopes (the stated convention).  Shrinking a distributed lateral
follower onto a point gives instead ``W'+ = exp(k_f / (R - rhoA c^2)) W'-``
(its log-mean), so the two differ at O((k_f / (R - rhoA c^2))^3) in the jump.
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import itertools
import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

__all__ = [
    "Band", "PointLoad", "RegionLoad", "RefinementError",
    "string_frequencies", "pinned_beam_stationary_frequencies", "beam_divergence_speed",
    "tension_profile", "characteristic_determinant", "refine_eigenvalue",
    "exact_eigenvalues", "collocation_eigenvalues",
]

KINDS = ("spring", "damper", "mass", "follower")
COMPONENTS = ("lateral", "inline", "both")


class RefinementError(RuntimeError):
    """An eigenvalue could not be located or verified to the requested accuracy."""


# --------------------------------------------------------------------------- BLAS threads
@functools.lru_cache(maxsize=1)
def _openblas_controls():
    """(get, set) pairs of the OpenBLAS libraries loaded in this process (may be empty)."""
    out = []
    try:
        with open("/proc/self/maps") as fh:
            paths = sorted({ln.split()[-1] for ln in fh if "openblas" in ln.lower() and "/" in ln})
    except OSError:
        return out
    for path in paths:
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for stem in ("scipy_openblas", "openblas"):
            for suffix in ("64_", ""):
                get = getattr(lib, f"{stem}_get_num_threads{suffix}", None)
                put = getattr(lib, f"{stem}_set_num_threads{suffix}", None)
                if get is not None and put is not None:
                    get.restype, put.argtypes = ctypes.c_int, [ctypes.c_int]
                    out.append((get, put))
                    break
            else:
                continue
            break
    return out


@contextlib.contextmanager
def _one_blas_thread():
    """Run small dense linear algebra single-threaded (threads only cost time here)."""
    saved = []
    try:
        for get, put in _openblas_controls():
            saved.append((put, get()))
            put(1)
    except Exception:   # pragma: no cover - best effort only
        pass
    try:
        yield
    finally:
        for put, n in saved:
            put(n)


# --------------------------------------------------------------------------- problem description
@dataclass(frozen=True)
class Band:
    """Travelling band on a simply supported span.

    Parameters
    ----------
    span : float
        Span length ``l`` [m].
    mass_per_length : float
        ``rhoA`` [kg/m].
    bending_stiffness : float
        ``EI`` [N m^2]; 0 gives a string.
    tension : float
        Set tension ``R0`` [N].
    speed : float
        Transport speed ``c`` [m/s].
    eta, xi : float
        Tension model ``R = R0 + eta rhoA c^2 - xi F_total + F(x)``.
    """

    span: float
    mass_per_length: float
    bending_stiffness: float
    tension: float
    speed: float
    eta: float = 0.0
    xi: float = 0.0

    @property
    def is_beam(self) -> bool:
        return self.bending_stiffness > 0.0


def _check_kind(kind, components):
    if kind not in KINDS:
        raise ValueError(f"kind must be one of {KINDS}, got {kind!r}")
    if components not in COMPONENTS:
        raise ValueError(f"components must be one of {COMPONENTS}, got {components!r}")


@dataclass(frozen=True)
class PointLoad:
    """Concentrated load at ``at`` (``0 < at < span``).

    Parameters
    ----------
    kind : {"spring", "damper", "mass", "follower"}
    value : float
        N/m, N s/m, kg, or follower magnitude N.
    at : float
        Position [m].
    components : {"lateral", "inline", "both"}
        Which follower components act (ignored for other kinds).
    """

    kind: str
    value: float
    at: float
    components: str = "both"

    def __post_init__(self):
        _check_kind(self.kind, self.components)


@dataclass(frozen=True)
class RegionLoad:
    """Load distributed uniformly over ``region = (x1, x2)``.

    Parameters
    ----------
    kind : {"spring", "damper", "mass", "follower"}
    value : float
        Per metre: N/m^2, N s/m^2, kg/m, or follower N/m.
    region : tuple of float
        ``(x1, x2)`` with ``0 <= x1 < x2 <= span``.
    components : {"lateral", "inline", "both"}
        Which follower components act (ignored for other kinds).
    """

    kind: str
    value: float
    region: tuple = (0.0, 1.0)
    components: str = "both"

    def __post_init__(self):
        _check_kind(self.kind, self.components)
        object.__setattr__(self, "region", (float(self.region[0]), float(self.region[1])))
        if not self.region[0] < self.region[1]:
            raise ValueError("region must satisfy x1 < x2")


def _lateral(load):
    return load.kind == "follower" and load.components in ("lateral", "both")


def _inline(load):
    return load.kind == "follower" and load.components in ("inline", "both")


# --------------------------------------------------------------------------- closed forms
def string_frequencies(tension, mass_per_length, span, speed, count):
    """Natural frequencies of a travelling pinned string.

    Parameters
    ----------
    tension, mass_per_length, span, speed : float
        Acting tension ``R`` [N], ``rhoA`` [kg/m], ``l`` [m], ``c`` [m/s].
    count : int
        Number of modes.

    Returns
    -------
    ndarray
        ``omega_n = n pi (a^2 - c^2) / (a l)`` [rad/s], ``a = sqrt(R / rhoA)``.
    """
    a = math.sqrt(tension / mass_per_length)
    n = np.arange(1, count + 1)
    return n * np.pi * (a * a - speed * speed) / (a * span)


def pinned_beam_stationary_frequencies(tension, mass_per_length, bending_stiffness, span, count):
    """Natural frequencies of a stationary pinned beam under tension.

    Returns
    -------
    ndarray
        ``omega_n = (n pi / l)^2 sqrt(EI / rhoA) sqrt(1 + R l^2 / (EI n^2 pi^2))`` [rad/s].
    """
    n = np.arange(1, count + 1)
    return ((n * np.pi / span) ** 2 * math.sqrt(bending_stiffness / mass_per_length)
            * np.sqrt(1.0 + tension * span ** 2 / (bending_stiffness * (n * np.pi) ** 2)))


def beam_divergence_speed(tension, mass_per_length, bending_stiffness, span):
    """First divergence speed of a travelling pinned beam.

    Returns
    -------
    float
        ``c_cr = sqrt(R / rhoA + (EI / rhoA) (pi / l)^2)`` [m/s].
    """
    return math.sqrt(tension / mass_per_length
                     + bending_stiffness / mass_per_length * (math.pi / span) ** 2)


# --------------------------------------------------------------------------- layout into pieces
@dataclass
class _Piece:
    xa: float
    xb: float
    spring: float
    damper: float
    mass: float
    follower: float      # distributed lateral follower, N/m
    slope: float         # dR/dx from distributed in-line followers, N/m
    ra: float            # tension just right of xa

    @property
    def length(self):
        return self.xb - self.xa

    @property
    def rb(self):
        return self.ra + self.slope * self.length

    def tension(self, x):
        return self.ra + self.slope * (np.asarray(x) - self.xa)


@dataclass
class _Joint:
    x: float
    spring: float
    damper: float
    mass: float
    follower: float      # lateral point follower, N
    r_left: float
    r_right: float


class _Layout:
    """Band and loads split into pieces of smooth coefficients."""

    def __init__(self, band, loads):
        loads = tuple(loads)
        l = float(band.span)
        tol = 1e-12 * l
        pts = [0.0, l]
        for ld in loads:
            if isinstance(ld, PointLoad):
                if not tol < ld.at < l - tol:
                    raise ValueError(f"point load must lie strictly inside the span: {ld}")
                pts.append(float(ld.at))
            elif isinstance(ld, RegionLoad):
                x1, x2 = ld.region
                if x1 < -tol or x2 > l + tol:
                    raise ValueError(f"region must lie within the span: {ld}")
                pts += [min(max(x1, 0.0), l), min(max(x2, 0.0), l)]
            else:
                raise TypeError(f"unknown load {ld!r}")
        pts.sort()
        bps = [pts[0]]
        for p in pts[1:]:
            if p - bps[-1] > tol:
                bps.append(p)
        bps[-1] = l
        self.band, self.loads, self.breakpoints = band, loads, np.array(bps)
        self.beam = band.is_beam
        self.order = 4 if self.beam else 2

        def snap(x):
            return float(self.breakpoints[np.argmin(abs(self.breakpoints - x))])

        rho, c = band.mass_per_length, band.speed
        f_total = 0.0
        for ld in loads:
            if _inline(ld):
                f_total += ld.value * (1.0 if isinstance(ld, PointLoad) else ld.region[1] - ld.region[0])
        base = band.tension + band.eta * rho * c * c - band.xi * f_total

        def f_inline(x):   # F(x+) at a breakpoint x
            acc = 0.0
            for ld in loads:
                if not _inline(ld):
                    continue
                if isinstance(ld, PointLoad):
                    acc += ld.value if snap(ld.at) <= x else 0.0
                else:
                    x1, x2 = snap(ld.region[0]), snap(ld.region[1])
                    acc += ld.value * min(max(x - x1, 0.0), x2 - x1)
            return acc

        self.pieces = []
        for xa, xb in zip(bps[:-1], bps[1:]):
            xm = 0.5 * (xa + xb)
            d = dict(spring=0.0, damper=0.0, mass=0.0, follower=0.0, slope=0.0)
            for ld in loads:
                if isinstance(ld, RegionLoad) and snap(ld.region[0]) < xm < snap(ld.region[1]):
                    if ld.kind == "follower":
                        d["follower"] += ld.value if _lateral(ld) else 0.0
                        d["slope"] += ld.value if _inline(ld) else 0.0
                    else:
                        d[ld.kind] += ld.value
            self.pieces.append(_Piece(xa, xb, ra=base + f_inline(xa), **d))
        self.joints = []
        for i, x in enumerate(bps[1:-1]):
            d = dict(spring=0.0, damper=0.0, mass=0.0, follower=0.0)
            for ld in loads:
                if isinstance(ld, PointLoad) and snap(ld.at) == x:
                    if ld.kind == "follower":
                        d["follower"] += ld.value if _lateral(ld) else 0.0
                    else:
                        d[ld.kind] += ld.value
            self.joints.append(_Joint(x, r_left=self.pieces[i].rb, r_right=self.pieces[i + 1].ra, **d))
        for p in self.pieces:
            eff = rho * c * c - np.array([p.ra, p.rb])
            if not self.beam and np.any(eff >= 0.0):
                raise ValueError("string tension must exceed rhoA c^2 everywhere (subcritical)")

    def poly(self, piece, lam, tension=None):
        """Dispersion polynomial in k (highest power first) for a piece."""
        b = self.band
        rho, c = b.mass_per_length, b.speed
        r = piece.ra if tension is None else tension
        low = [rho * c * c - r, 2 * rho * c * lam + piece.follower - piece.slope,
               (rho + piece.mass) * lam * lam + piece.damper * lam + piece.spring]
        return np.array(([b.bending_stiffness, 0.0] if self.beam else []) + low, dtype=complex)

    def omega_scale(self):
        b = self.band
        return (math.pi / b.span) * math.sqrt(abs(b.tension) / b.mass_per_length
                                              + b.bending_stiffness / b.mass_per_length
                                              * (math.pi / b.span) ** 2)


def tension_profile(band, loads, x):
    """Tension ``R(x)`` [N] acting in the band (right-continuous at point loads).

    Parameters
    ----------
    band : Band
    loads : sequence of PointLoad or RegionLoad
    x : array_like
        Positions in ``[0, span]``.

    Returns
    -------
    ndarray
    """
    lay = _Layout(band, loads)
    x = np.atleast_1d(np.asarray(x, float))
    out = np.empty_like(x)
    for i, xi in enumerate(x):
        j = min(np.searchsorted(lay.breakpoints, xi, side="right") - 1, len(lay.pieces) - 1)
        out[i] = lay.pieces[j].tension(xi)
    return out


def _roots(coef):
    k = np.roots(coef)
    dcoef = np.polyder(coef)
    for _ in range(2):   # Newton polish
        dp = np.polyval(dcoef, k)
        ok = dp != 0
        k[ok] -= np.polyval(coef, k[ok]) / dp[ok]
    return k


# --------------------------------------------------------------------------- determinant route
class _Determinant:
    """Characteristic determinant whose scalings are frozen at ``lam_ref``.

    Freezing (root ordering, reference ends, wavenumber scale, row norms,
    sub-interval counts) makes the function analytic in ``lam`` near
    ``lam_ref``, which the secant iteration needs.
    """

    def __init__(self, layout, lam_ref, series=False):
        self.lay = lay = layout
        lam_ref = complex(lam_ref)
        m = lay.order
        self.kinds, self.prev, self.xref = [], [], []
        kap = math.pi / lay.band.span
        for p in lay.pieces:
            if p.slope == 0.0 and not series:
                k = _roots(lay.poly(p, lam_ref))
                self.kinds.append("exp")
                self.prev.append(k)
                self.xref.append(np.where(k.real > 0.0, p.xb, p.xa))
                kap = max(kap, np.max(abs(k)))
            else:
                self.kinds.append("series")
                self.prev.append(None)
                self.xref.append(None)
                for r in (p.ra, p.rb):
                    kap = max(kap, np.max(abs(_roots(lay.poly(p, lam_ref, tension=r)))))
        self.kappa = kap
        self.nsub = []
        for p, kind in zip(lay.pieces, self.kinds):
            if kind == "exp":
                self.nsub.append(0)
                continue
            n = math.ceil(kap * p.length / 1.5)
            if not lay.beam and p.slope != 0.0:
                amin = min(abs(lay.band.mass_per_length * lay.band.speed ** 2 - r) for r in (p.ra, p.rb))
                n = max(n, math.ceil(2.0 * abs(p.slope) * p.length / amin))
            self.nsub.append(max(1, n))
        self.sizes = [m if kind == "exp" else m * n for kind, n in zip(self.kinds, self.nsub)]
        self.rownorm = None
        mat, _ = self.matrix(lam_ref)
        self.rownorm = np.max(abs(mat), axis=1)

    # ---- piece blocks: (E_left, E_right, internal rows), scaled derivatives W^(q)/kappa^q
    def _exp_block(self, i, lam):
        p, m = self.lay.pieces[i], self.lay.order
        k = _roots(self.lay.poly(p, lam))
        prev = self.prev[i]
        best = min(itertools.permutations(range(m)),
                   key=lambda perm: sum(abs(k[list(perm)] - prev)))
        k = k[list(best)]
        self.prev[i] = k
        q = np.arange(m)[:, None]
        kk = (k / self.kappa)[None, :] ** q
        el = kk * np.exp(k * (p.xa - self.xref[i]))
        er = kk * np.exp(k * (p.xb - self.xref[i]))
        vand = 1.0 + 0j
        for a, b in itertools.combinations(range(m), 2):
            vand *= (k[a] - k[b]) / self.kappa
        return el, er, np.zeros((0, m), complex), vand

    def _series_block(self, i, lam):
        lay, p, m = self.lay, self.lay.pieces[i], self.lay.order
        b = lay.band
        rho, c, ei, kap = b.mass_per_length, b.speed, b.bending_stiffness, self.kappa
        nsub = self.nsub[i]
        h = p.length / nsub
        x0 = p.xa + h * (np.arange(nsub) + 0.5)
        a0 = rho * c * c - p.tension(x0)                   # (nsub,)
        bb = 2 * rho * c * lam + p.follower - p.slope
        qq = (rho + p.mass) * lam * lam + p.damper * lam + p.spring
        g = p.slope
        if lay.beam:   # W'''' + al W'' - ga s W'' + be W' + q W = 0 in s = kappa (x - x0)
            al, ga, be, q0 = a0 / (ei * kap ** 2), g / (ei * kap ** 3), bb / (ei * kap ** 3), qq / (ei * kap ** 4)
        else:          # (al - ga s) W'' + be W' + q W = 0
            al, ga, be, q0 = a0 + 0j, g / kap, bb / kap, qq / kap ** 2
        smax = 0.5 * kap * h
        coef = [np.zeros((nsub, m), complex) for _ in range(m)]
        for j in range(m):
            coef[j][:, j] = 1.0 / math.factorial(j)
        # coef[n] has shape (nsub, m basis)
        n, small = 0, 0
        scale = 1.0
        while True:
            if lay.beam:
                new = -(al[:, None] * (n + 1) * (n + 2) * coef[n + 2]
                        + (be - ga * n) * (n + 1) * coef[n + 1] + q0 * coef[n]) / ((n + 1) * (n + 2) * (n + 3) * (n + 4))
            else:
                new = -((be - ga * n) * (n + 1) * coef[n + 1] + q0 * coef[n]) / (al[:, None] * (n + 1) * (n + 2))
            coef.append(new)
            n += 1
            size = np.max(abs(new)) * smax ** (n + m - 1) * (n + m) ** m
            scale = max(scale, size)
            small = small + 1 if size < 1e-18 * scale else 0
            if small >= 4:
                break
            if n > 2000:
                raise RefinementError("power series did not converge")
        cf = np.array(coef)                                  # (nterms, nsub, m)
        nt = cf.shape[0]
        nn = np.arange(nt)

        def evaluate(s):
            out = np.zeros((m, nsub, m), complex)
            for qd in range(m):
                fac = np.array([math.perm(int(v), qd) if v >= qd else 0 for v in nn], float)
                pw = np.array([s ** (v - qd) if v >= qd else 0.0 for v in nn])
                out[qd] = np.tensordot(fac * pw, cf, axes=(0, 0))
            return out                                        # (q, sub, basis)

        left, right = evaluate(-smax), evaluate(smax)
        size = m * nsub
        el = np.zeros((m, size), complex)
        er = np.zeros((m, size), complex)
        el[:, :m] = left[:, 0, :]
        er[:, size - m:] = right[:, -1, :]
        rows = np.zeros((m * (nsub - 1), size), complex)
        for s in range(nsub - 1):
            rows[s * m:(s + 1) * m, s * m:(s + 1) * m] = right[:, s, :]
            rows[s * m:(s + 1) * m, (s + 1) * m:(s + 2) * m] = -left[:, s + 1, :]
        return el, er, rows, 1.0 + 0j

    def matrix(self, lam):
        lam = complex(lam)
        lay, m, kap = self.lay, self.lay.order, self.kappa
        b = lay.band
        rho, c, ei = b.mass_per_length, b.speed, b.bending_stiffness
        offs = np.concatenate([[0], np.cumsum(self.sizes)])
        ntot = offs[-1]
        blocks, vand = [], 1.0 + 0j
        for i, kind in enumerate(self.kinds):
            blk = self._exp_block(i, lam) if kind == "exp" else self._series_block(i, lam)
            blocks.append(blk)
            vand *= blk[3]
        rows = []

        def row(parts):
            r = np.zeros(ntot, complex)
            for i, vec in parts:
                r[offs[i]:offs[i + 1]] += vec
            rows.append(r)

        bc = (0, 2) if lay.beam else (0,)
        last = len(lay.pieces) - 1
        for q in bc:
            row([(0, blocks[0][0][q])])
        for i, jt in enumerate(lay.joints):
            elr, err_ = blocks[i + 1][0], blocks[i][1]
            z = jt.spring + jt.damper * lam + jt.mass * lam * lam
            for q in range(m - 1):
                row([(i, err_[q]), (i + 1, -elr[q])])
            if lay.beam:
                dr = jt.r_right - jt.r_left
                s = 1.0 / (ei * kap ** 3)
                row([(i + 1, s * (ei * kap ** 3 * elr[3] - 0.5 * (dr - jt.follower) * kap * elr[1]
                                  + 0.5 * z * elr[0])),
                     (i, s * (-ei * kap ** 3 * err_[3] - 0.5 * (dr - jt.follower) * kap * err_[1]
                              + 0.5 * z * err_[0]))])
            else:
                ep, em = jt.r_right - rho * c * c, jt.r_left - rho * c * c
                s = 1.0 / (max(abs(ep), abs(em)) * kap)
                row([(i + 1, s * (ep - 0.5 * jt.follower) * kap * elr[1]),
                     (i, s * (-(em + 0.5 * jt.follower) * kap * err_[1] - z * err_[0]))])
        for q in bc:
            row([(last, blocks[last][1][q])])
        for i, blk in enumerate(blocks):
            for r in blk[2]:
                row([(i, r)])
        mat = np.array(rows)
        if self.rownorm is not None:
            mat = mat / self.rownorm[:, None]
        return mat, vand

    def __call__(self, lam):
        mat, vand = self.matrix(lam)
        return complex(np.linalg.det(mat) / vand)


def characteristic_determinant(band, loads, lam, series=False):
    """Scaled characteristic determinant ``D(lam)``.

    Parameters
    ----------
    band : Band
    loads : sequence of PointLoad or RegionLoad
    lam : complex
        Trial eigenvalue [1/s].
    series : bool, optional
        Use power series (instead of exponentials) in every piece; a piece
        with linearly varying tension always uses series.

    Returns
    -------
    complex
        ``D(lam)``; zero exactly at eigenvalues.  Rows are normalised at
        ``lam`` itself, so ``|D|`` is of order one away from eigenvalues.
    """
    return _Determinant(_Layout(band, loads), lam, series)(lam)


def refine_eigenvalue(band, loads, guess, tol=1e-13, maxiter=60, series=False, scale=None):
    """Exact eigenvalue nearest ``guess`` by secant iteration on the determinant.

    Parameters
    ----------
    band : Band
    loads : sequence of PointLoad or RegionLoad
    guess : complex
        Starting value [1/s].
    tol : float, optional
        Required relative step size at convergence.
    maxiter : int, optional
    series : bool, optional
        See :func:`characteristic_determinant`.
    scale : float, optional
        Magnitude for relative tolerances; ``max(|guess|, omega_1 / 100)`` by default.

    Returns
    -------
    complex

    Raises
    ------
    RefinementError
        If the iteration does not converge or ``|D|`` at the result is not
        negligible compared with its variation nearby.
    """
    lay = _Layout(band, loads)
    guess = complex(guess)
    if scale is None:
        scale = max(abs(guess), 1e-2 * lay.omega_scale())
    det = _Determinant(lay, guess, series)
    x0, x1 = guess, guess + 1e-7 * scale * (1 + 1j)
    f0, f1 = det(x0), det(x1)
    converged = False
    for _ in range(maxiter):
        if f1 == f0:
            converged = abs(x1 - x0) <= tol * scale
            break
        x2 = x1 - f1 * (x1 - x0) / (f1 - f0)
        x0, f0 = x1, f1
        x1, f1 = x2, det(x2)
        if abs(x1 - x0) <= tol * scale:
            converged = True
            break
    if not converged or not np.isfinite(x1):
        raise RefinementError(f"secant iteration did not converge from {guess} (last {x1})")
    root = x1
    d0 = abs(det(root))
    delta = 1e-6 * scale
    d1 = min(abs(det(root + delta * u)) for u in (1, -1, 1j, -1j))
    if not d0 <= 1e-4 * d1:
        raise RefinementError(f"|D| does not vanish at {root}: |D| = {d0:.3e}, nearby {d1:.3e}")
    return root


# --------------------------------------------------------------------------- collocation route
@functools.lru_cache(maxsize=64)
def _cheb_integration(n, kmax):
    """Chebyshev points on [-1, 1] (ascending) and k-fold integration matrices.

    ``J[k] @ f`` gives, at the points, the k-fold integral from -1 of the
    degree-``n`` interpolant of ``f`` (exact in coefficient space); the
    second return value holds the same integrals evaluated at t = 1.
    """
    th = np.pi * np.arange(n + 1) / n
    t = -np.cos(th)

    def cheb_at(x, deg):
        return np.cos(np.arange(deg + 1)[None, :] * np.arccos(np.clip(x, -1, 1))[:, None])

    w = np.ones(n + 1)
    w[[0, -1]] = 0.5
    to_coef = (2.0 / n) * cheb_at(t, n).T * w[None, :]
    to_coef[[0, -1]] *= 0.5

    def icoef(deg):   # coefficients of int_{-1}^t T_j, j = 0..deg
        out = np.zeros((deg + 2, deg + 1))
        out[0, 0] = out[1, 0] = 1.0
        if deg >= 1:
            out[2, 1], out[0, 1] = 0.25, -0.25
        for j in range(2, deg + 1):
            out[j + 1, j] += 1.0 / (2 * (j + 1))
            out[j - 1, j] -= 1.0 / (2 * (j - 1))
            out[0, j] -= (-1) ** (j + 1) / (2 * (j + 1)) - (-1) ** (j - 1) / (2 * (j - 1))
        return out

    jm, jend = [np.eye(n + 1)], [None]
    coef = to_coef
    for k in range(1, kmax + 1):
        coef = icoef(n + k - 1) @ coef
        jm.append(cheb_at(t, n + k) @ coef)
        jend.append(coef.sum(axis=0))
    return t, jm, jend


def _collocation_all(lay, degrees):
    """Collocation discretisation as a quadratic pencil (:class:`_Pencil`).

    Integrated formulation: in each piece the unknowns are the nodal values
    of ``u = W^(m)`` (m = 4 beam, 2 string) plus ``W^(q)(x_a)``, q < m; lower
    derivatives follow by spectral integration, which avoids the
    ill-conditioning of high-order differentiation matrices.
    """
    b = lay.band
    rho, c, ei = b.mass_per_length, b.speed, b.bending_stiffness
    m = lay.order
    degrees = [int(d) for d in degrees]
    offs = np.concatenate([[0], np.cumsum([d + 1 + m for d in degrees])])
    ntot = offs[-1]
    mats = [np.zeros((ntot, ntot)) for _ in range(3)]
    ends = []
    r = 0
    for i, p in enumerate(lay.pieces):
        n = degrees[i]
        t, jm, jend = _cheb_integration(n, m)
        npc = n + 1 + m
        h = 0.5 * p.length
        x = p.xa + h * (t + 1.0)
        g = []
        left, right = np.zeros((m, npc)), np.zeros((m, npc))
        for q in range(m + 1):
            gq = np.zeros((n + 1, npc))
            gq[:, :n + 1] = jm[m - q] * h ** (m - q)
            for rr in range(q, m):
                gq[:, n + 1 + rr] = (x - p.xa) ** (rr - q) / math.factorial(rr - q)
            g.append(gq)
            if q < m:
                left[q, n + 1 + q] = 1.0
                right[q, :n + 1] = jend[m - q] * h ** (m - q)
                for rr in range(q, m):
                    right[q, n + 1 + rr] = p.length ** (rr - q) / math.factorial(rr - q)
        ends.append((left, right))
        op0 = (rho * c * c - p.tension(x))[:, None] * g[2] + (p.follower - p.slope) * g[1] + p.spring * g[0]
        if lay.beam:
            op0 = op0 + ei * g[4]
        op1 = 2 * rho * c * g[1] + p.damper * g[0]
        op2 = (rho + p.mass) * g[0]
        cols = slice(offs[i], offs[i + 1])
        for mat, op in zip(mats, (op0, op1, op2)):
            mat[r:r + n + 1, cols] = op
        r += n + 1

    def put(k, piece, vec):
        mats[k][r, offs[piece]:offs[piece + 1]] += vec

    bc = (0, 2) if lay.beam else (0,)
    last = len(lay.pieces) - 1
    for q in bc:
        put(0, 0, ends[0][0][q])
        r += 1
    for i, jt in enumerate(lay.joints):
        L, R = ends[i][1], ends[i + 1][0]
        for q in range(m - 1):
            put(0, i, L[q])
            put(0, i + 1, -R[q])
            r += 1
        if lay.beam:
            dr = jt.r_right - jt.r_left
            put(0, i + 1, ei * R[3] - 0.5 * (dr - jt.follower) * R[1])
            put(0, i, -ei * L[3] - 0.5 * (dr - jt.follower) * L[1] + jt.spring * L[0])
            put(1, i, jt.damper * L[0])
            put(2, i, jt.mass * L[0])
        else:
            ep, em = jt.r_right - rho * c * c, jt.r_left - rho * c * c
            put(0, i + 1, (ep - 0.5 * jt.follower) * R[1])
            put(0, i, -(em + 0.5 * jt.follower) * L[1] - jt.spring * L[0])
            put(1, i, -jt.damper * L[0])
            put(2, i, -jt.mass * L[0])
        r += 1
    for q in bc:
        put(0, last, ends[last][1][q])
        r += 1
    assert r == ntot
    s = lay.omega_scale()
    a0, a1, a2 = mats[0], mats[1] * s, mats[2] * s * s
    rn = np.maximum(np.maximum(abs(a0).max(axis=1), abs(a1).max(axis=1)), abs(a2).max(axis=1))
    return _Pencil(a0 / rn[:, None], a1 / rn[:, None], a2 / rn[:, None], s)


class _Pencil:
    """``Q(mu) = mu^2 A2 + mu A1 + A0`` with ``lam = s mu``."""

    def __init__(self, a0, a1, a2, s):
        self.a0, self.a1, self.a2, self.s = a0, a1, a2, s

    def eigenvalues(self):
        """All finite eigenvalues ``lam`` by QZ on the first companion linearisation."""
        n = self.a0.shape[0]
        eye, zero = np.eye(n), np.zeros((n, n))
        big_a = np.block([[zero, eye], [-self.a0, -self.a1]])
        big_b = np.block([[eye, zero], [zero, self.a2]])
        alpha, beta = sla.eig(big_a, big_b, right=False, homogeneous_eigvals=True)
        fin = abs(beta) > 1e-10 * abs(alpha)
        return self.s * alpha[fin] / beta[fin]

    def newton(self, lam, floor=0.0, maxiter=30):
        """Polish an eigenvalue (Newton on log det Q); None if it does not converge.

        Converged when the step is below ``1e-12 max(|lam|, floor)``, which
        quadratic convergence reaches at the rounding floor.
        """
        mu = complex(lam) / self.s
        fl = floor / self.s
        for _ in range(maxiter):
            q = mu * mu * self.a2 + mu * self.a1 + self.a0
            dq = 2 * mu * self.a2 + self.a1
            try:
                tr = np.trace(np.linalg.solve(q, dq))
            except np.linalg.LinAlgError:
                return self.s * mu
            if tr == 0 or not np.isfinite(tr):
                return None
            step = 1.0 / tr
            mu -= step
            if abs(step) <= 1e-12 * max(abs(mu), fl):
                return self.s * mu
        return None


def _order(lams):
    """Real eigenvalues first (ascending), then the rest ascending by imaginary part."""
    real = abs(lams.imag) <= 1e-9 * abs(lams)
    return lams[np.lexsort((np.where(real, lams.real, lams.imag), np.where(real, 0.0, 1.0)))]


def _select(lams):
    """Finite eigenvalues with non-negative imaginary part, ordered."""
    lams = lams[np.isfinite(lams)]
    return _order(lams[lams.imag >= -1e-9 * abs(lams)])


_CACHE = {}


_MAX_DEGREE = 160


def _degrees_needed(lay, lams):
    """Chebyshev degree per piece that resolves the travelling waves at ``lams``."""
    need = []
    for p in lay.pieces:
        kmax = math.pi / lay.band.span
        for lam in lams:
            for r in (p.ra, p.rb):
                kmax = max(kmax, np.max(abs(_roots(lay.poly(p, lam, tension=r)))))
        need.append(min(_MAX_DEGREE, math.ceil(24 + 0.6 * kmax * p.length)))
    return np.array(need)


def collocation_eigenvalues(band, loads, count, points_per_piece=None, verify=True):
    """Eigenvalues by Chebyshev collocation, independent of the determinant.

    In each piece the unknowns are the Chebyshev nodal values of the highest
    derivative (``W''''`` beam, ``W''`` string) plus the left-end values of
    the lower derivatives; the equation of motion is collocated at every
    node in integrated form, the pieces are coupled by the interface
    conditions, and the quadratic eigenvalue problem is solved by QZ on a
    companion linearisation.  Each wanted eigenvalue is then polished by
    Newton's method on the discretised problem and re-solved on a grid 12
    degrees finer: values that move by more than 1e-3 are discarded as
    spurious, the others must agree to 1e-11 (relative).

    Parameters
    ----------
    band : Band
    loads : sequence of PointLoad or RegionLoad
    count : int
        Number of eigenvalues returned.
    points_per_piece : int, optional
        Chebyshev degree in every piece.  By default each piece gets a
        degree from the largest wavenumber it must carry
        (``24 + 0.6 |k|_max L_piece``, at most 160), raised until converged.
    verify : bool, optional
        Raise if a returned eigenvalue is not reproduced to 1e-11 by the
        finer grid.

    Returns
    -------
    ndarray of complex
        Real eigenvalues first (ascending), then those with positive
        imaginary part ascending by imaginary part.

    Raises
    ------
    RefinementError
        Too few resolved eigenvalues, or one not converged in the grid.
    """
    key = (band, tuple(loads), count, points_per_piece, verify)
    if key in _CACHE:
        return _CACHE[key].copy()
    with _one_blas_thread():
        out = _collocation_search(band, loads, count, points_per_piece, verify)
    _CACHE[key] = out.copy()
    return out


def _collocation_search(band, loads, count, points_per_piece, verify):
    lay = _Layout(band, loads)
    b = lay.band
    floor = 1e-2 * lay.omega_scale()
    if points_per_piece is None:
        k = (count + 1) * math.pi / b.span
        deg = _degrees_needed(lay, [1j * k * math.sqrt((abs(b.tension) + b.bending_stiffness * k * k)
                                                       / b.mass_per_length)])
    else:
        deg = np.full(len(lay.pieces), int(points_per_piece))
    rmax = max(max(abs(p.ra), abs(p.rb)) for p in lay.pieces)
    while True:
        coarse, fine = _collocation_all(lay, deg), _collocation_all(lay, deg + 12)
        k_res = min(d / p.length for d, p in zip(deg, lay.pieces))
        cutoff = 10.0 * (abs(b.speed) * k_res + math.sqrt(
            (rmax * k_res ** 2 + b.bending_stiffness * k_res ** 4) / b.mass_per_length))
        raw = coarse.eigenvalues()
        out, bad = [], None
        for lam in _select(raw[abs(raw) <= cutoff]):
            if len(out) == count:
                break
            tol = max(abs(lam), floor)
            pol = coarse.newton(lam, floor)
            if pol is None or abs(pol - lam) > 1e-6 * tol:
                continue
            chk = fine.newton(pol, floor)
            if chk is None or abs(chk - pol) > 1e-3 * tol:   # moves with the grid: spurious
                continue
            if pol.imag < -1e-9 * tol:   # real coefficients: take the conjugate partner
                pol, chk = pol.conjugate(), chk.conjugate()
            if any(abs(pol - v) <= 1e-9 * tol for v in out):
                continue
            if abs(chk - pol) > 1e-11 * tol and bad is None:
                bad = (pol, chk)
            out.append(pol)
        done = bad is None and len(out) == count
        if points_per_piece is not None:
            break
        need = _degrees_needed(lay, out) if out else deg
        if done and np.all(need <= deg):
            break
        new = np.minimum(np.maximum(need, deg if done else np.ceil(1.5 * deg)), _MAX_DEGREE).astype(int)
        if np.all(new <= deg):
            break
        deg = np.maximum(new, deg)
    if len(out) < count:
        raise RefinementError(f"only {len(out)} resolved collocation eigenvalues (degrees {deg.tolist()})")
    if verify and bad is not None:
        raise RefinementError(f"collocation eigenvalue {bad[0]} not converged (finer grid: {bad[1]}, "
                              f"degrees {deg.tolist()})")
    return _order(np.array(out))


def exact_eigenvalues(band, loads, count, points_per_piece=None, series=False):
    """First ``count`` exact eigenvalues, without outside guesses.

    Converged collocation eigenvalues are refined on the characteristic
    determinant (:func:`refine_eigenvalue`).

    Parameters
    ----------
    band : Band
    loads : sequence of PointLoad or RegionLoad
    count : int
    points_per_piece : int, optional
        Collocation degree for the starting values (adaptive by default).
    series : bool, optional
        See :func:`characteristic_determinant`.

    Returns
    -------
    ndarray of complex
        Ordered as :func:`collocation_eigenvalues`.

    Raises
    ------
    RefinementError
        If a refinement fails, differs from its (converged) collocation
        value by more than 1e-9 relative, or two converge to the same root.
    """
    guesses = collocation_eigenvalues(band, loads, count, points_per_piece)
    floor = 1e-2 * _Layout(band, loads).omega_scale()
    out = []
    for g in guesses:
        root = refine_eigenvalue(band, loads, g, series=series)
        if abs(root - g) > 1e-9 * max(abs(g), floor):
            raise RefinementError(f"determinant root {root} differs from collocation value {g}")
        out.append(root)
    out = np.array(out)
    for i, j in itertools.combinations(range(len(out)), 2):
        if abs(out[i] - out[j]) <= 1e-9 * max(abs(out[i]), floor):
            raise RefinementError("two starting values converged to the same eigenvalue")
    return _order(out)
