"""Closed loops of fixed controllers evaluated at many operating points: the engine of robustness grids.

:class:`ClosedLoopEvaluator` makes the plant at a point, closes the loop with
each controller through modal forms (:mod:`.modal_loop`, dense where that does
not certify), and returns stability, H2 norms, peak gains, ``b(P, K)`` and the
nu-gap from the design plant.
"""

from __future__ import annotations

import copy
import math
import re

import numpy as np
import scipy.linalg

from ..bounds import brief, check_kind
from ..errors import StudyError
from ..lti.cache import ArrayCache, array_key

__all__ = ["ClosedLoopEvaluator", "check_controller"]


def _h2_per_input(A, B, C):
    """H2 norms of ``C (sI - A)^-1 b_k`` for each column ``b_k`` of ``B`` (``A`` stable).

    One observability gramian serves every column: ``||T_k||^2 = b_k^T W_o b_k``
    with ``A^T W_o + W_o A + C^T C = 0``, solved on a TB01ID-balanced realisation (the fallback of the modal
    gramian: not on the modal one, whose transform would lose what the modal sum lost).
    """
    from ..lti.scaling import balance

    A, B, C = balance(A, B, C, method="tb01id")
    Wo = scipy.linalg.solve_continuous_lyapunov(A.T, -C.T @ C)
    Wo = 0.5 * (Wo + Wo.T)
    return np.sqrt(np.maximum(np.einsum("ik,ij,jk->k", B, Wo, B), 0.0))


def _peak(A, B, C, stable, D=None, eigenvectors=None):
    """``(||C (sI - A)^-1 B + D||_inf, frequency)``; ``(inf, inf)`` when unstable.

    ``eigenvectors``: ``(lam, V)`` of ``A`` where known (the plant's modal form, a certified modal loop's), for the
    modal sweep, up to the modal loop's condition limit (see
    :func:`sawblade.lti.norms.hinf_norm_matrices`: the norm is certified on ``A`` all the same).
    """
    from ..closedloop.modal_loop import MAX_CONDITION
    from ..lti.frequency import MODAL_CONDITION
    from ..lti.norms import hinf_norm_matrices

    if not stable:
        return math.inf, math.inf
    D = np.zeros((C.shape[0], B.shape[1])) if D is None else D
    gain, omega = hinf_norm_matrices(A, B, C, D, eigenvectors=eigenvectors,
                                     condition=MODAL_CONDITION if eigenvectors is None else MAX_CONDITION)
    return float(gain), float(omega)


def _grid_margin(plant, controller, closed_poles, sign=-1):
    """``b(P, K)`` from a frequency sweep of the loop (:func:`sawblade.robust.loop_sigma`).

    The sweep passes through the frequency of every plant, controller and
    closed-loop pole (with points a few half-bandwidths either side of the
    lightly damped closed-loop ones: the supremum of a lightly damped loop sits
    at a closed-loop resonance) and polished around its highest local maxima.
    Not certified by a Hamiltonian test: use
    :func:`sawblade.robust.stability_margin` for that (the tests compare the two).
    """
    from ..lti.frequency import maximise, sweep_grid
    from ..robust.margin import loop_sigma

    gain = _siso_loop_gain(plant, controller, sign)
    if gain is None:
        def gain(w):
            return loop_sigma(plant.response(w), controller.response(w), sign)

    open_poles = np.concatenate([plant.poles, controller.poles])
    # the resonance at a lightly damped closed-loop pole is bracketed by the points half a bandwidth and
    # two bandwidths either side of it (finer offsets only add cost: the polishing resolves the peak)
    grid = np.unique(np.concatenate([sweep_grid(closed_poles, points_per_decade=20, offsets=(-2, -0.5, 0.5, 2)),
                                     np.abs(open_poles), np.abs(open_poles.imag)]))
    # no refinement passes: every resonance is sampled at its centre and bracketed, which is all the
    # polishing of the highest local maxima needs (refining the slopes only repeated it, 5 calls a loop)
    peak, _ = maximise(gain, grid, passes=0)
    at_infinity = float(gain(np.array([np.inf]))[0])
    return 1.0 / max(peak, at_infinity, 1.0)


#: frequencies per block of :func:`_siso_loop_gain`'s modal sums (128 x 100 modes: 200 KiB of complex)
_GAIN_BLOCK = 128


def _siso_loop_gain(plant, controller, sign):
    """``omega -> sigma_max`` of the four-block map of a SISO loop from modal sums, or None.

    ``sqrt((1 + |P|^2)(1 + |K|^2)) / |1 - sign K P|`` with ``P`` and ``K`` summed
    over their modes directly: the polishing calls it several times on small
    sets of frequencies, where the general response's bookkeeping would cost
    more than the sums.
    """
    from ..lti.frequency import ModalResponse

    parts = []
    for system in (plant, controller):
        D = np.asarray(system.D, dtype=float)
        if D.shape != (1, 1):
            return None
        if isinstance(system, ModalResponse):
            parts.append((system.poles, system._residues[:, 0], float(D[0, 0])))
        elif getattr(system, "n", None) == 0:
            parts.append((np.zeros(0, dtype=complex), np.zeros(0, dtype=complex), float(D[0, 0])))
        else:
            return None
    (pp, pr, pd), (kp, kr, kd) = parts

    def modal_sum(s, poles, residues, feedthrough):
        out = np.empty(s.shape[0], dtype=complex)
        for start in range(0, s.shape[0], _GAIN_BLOCK):       # blocks that stay in a core's cache
            resolvent = s[start:start + _GAIN_BLOCK] - poles[None, :]
            np.reciprocal(resolvent, out=resolvent)
            out[start:start + _GAIN_BLOCK] = resolvent @ residues
        return out + feedthrough

    def gain(omega):
        w = np.asarray(omega, dtype=float)
        finite = np.isfinite(w)
        s = 1j * np.where(finite, w, 0.0)[:, None]
        P = np.where(finite, modal_sum(s, pp, pr, pd), pd)
        K = np.where(finite, modal_sum(s, kp, kr, kd), kd)
        return np.sqrt((1.0 + np.abs(P) ** 2) * (1.0 + np.abs(K) ** 2)) / np.abs(1.0 - sign * K * P)

    return gain


def _dense_loop(loop, K):
    """The closed loop ``u = -K y`` of ``loop = (A, B, C, D, forces, deflections)``, state-scaled:
    ``(Acl, Bcl, Ccl, Dcl, t)``, ``t`` the diagonal of the scaling (see :func:`sawblade.lti.scaling.balance`)."""
    from ..lti.loops import lft_matrices
    from ..lti.scaling import balance

    Acl, Bcl, Ccl, Dcl = lft_matrices(*loop, K, -1)
    Acl, Bcl, Ccl, t = balance(Acl, Bcl, Ccl, scaling=True)
    return Acl, Bcl, Ccl, Dcl, t


def _closed_loop(loop, plant_form, K, K_form):
    """``(poles, stable, [H2 per force], dense, vectors)`` of the loop ``u = -K y`` (H2 ``inf`` where unstable).

    The structured route (:func:`sawblade.modal_loop.closed_loop_spectrum`,
    from the modal forms of plant and controller, ``(modal form, t)``) when it
    certifies the spectrum and the stability decision (no eigenvalue disc
    straddles the stability boundary); else a dense eigensolver on the
    assembled loop, with a Lyapunov solve where its eigenvectors are ill
    conditioned. ``dense``: :func:`_dense_loop` where it was assembled, else
    None; ``vectors``: the structured route's eigenvectors in the loop's
    states, built on demand (``() -> V``), else None.
    """
    from ..lti.cache import eigendecomposition
    from ..lti.stability import is_stable, stability_slack
    from ..closedloop.modal_loop import closed_loop_spectrum, modal_h2_norms, state_vectors

    forces = loop[4]
    spectrum = None
    if plant_form is not None and K_form is not None:
        spectrum = closed_loop_spectrum(plant_form[0], K_form[0], forces, loop[5], sign=-1)
    if spectrum is not None:
        lam = spectrum.poles
        if np.all(np.abs(stability_slack(lam)) > spectrum.radius):
            stable = is_stable(lam)
            h2 = spectrum.h2_norms() if stable and not np.any(spectrum.D) else np.full(forces, math.inf)
            if h2 is not None:   # (None: the modal gramian's terms cancel beyond its budget; the dense loop)
                return lam, stable, h2.tolist(), None, lambda: state_vectors(plant_form, K_form, spectrum.X)
    dense = _dense_loop(loop, K)
    Acl, Bcl, Ccl, Dcl, _ = dense
    lam, V = eigendecomposition(Acl)
    stable = is_stable(lam)
    if not stable or np.any(Dcl):
        return lam, stable, [math.inf] * forces, dense, None
    norms = modal_h2_norms(lam, V, Bcl, Ccl)
    return lam, stable, (_h2_per_input(Acl, Bcl, Ccl) if norms is None else norms).tolist(), dense, None


class ClosedLoopEvaluator:
    """Closed-loop measures of fixed controllers at any operating point of a study.

    Parameters
    ----------
    study : Study
        Blade, actuators, sensors and disturbances; its operating point is the
        design point ``P0`` of the nu-gap.
    controllers : dict
        ``{name: K}``, python-control systems for ``u = -K y``.
    margin : bool
        Compute ``b(P, K)`` (the costliest measure).
    nugap : bool
        Compute ``delta_nu(P0, P)``.
    peak : bool
        Compute the peak gain ``||T_k||_inf`` from each disturbance force to the
        deflection (the worst steady-state sinusoidal amplification [m/N]) and
        its frequency, open and closed loop.
    certified : bool
        Compute ``b(P, K)`` with :func:`sawblade.robust.stability_margin` (a
        Hamiltonian certificate, several times slower) instead of the sweep of
        the loop's frequency response through every pole's frequency (agrees
        to ~1e-11 on the shipped examples; tests/test_robustness.py compares them).

    Notes
    -----
    A point is ``{parameter: value}`` with study names (``speed``,
    ``tension``, ``eta``, ``load.0.value``, ``blade.thickness``...). Affine
    parameters recombine the matrices assembled once; any other parameter
    rebuilds the model through :meth:`Study.replace` (with every check of the
    study file).

    At each point the plant is diagonalised once; the controllers were
    diagonalised when the evaluator was made. Each closed loop's eigenvalues
    and eigenvectors then come from its diagonal-plus-low-rank form in those
    coordinates (:func:`sawblade.modal_loop.closed_loop_spectrum`, certified
    by residuals and an eigenvalue disc radius), its H2 norms from the modal
    gramian and ``b(P, K)`` from a sweep of the loop's gain summed over the
    modes of plant and controller. Where the structured route does not
    certify its result, the loop is assembled and solved densely.
    """

    def __init__(self, study, controllers, margin=True, nugap=True, peak=False, certified=False):
        import control as ct

        from ..closedloop.evaluator import check_controller
        from ..lti.statespace import matrices
        from ..plant import plant
        from ..lti.frequency import ModalResponse, frequency_model
        from ..lti.scaling import balance

        if not study.actuators or not study.sensors:
            raise StudyError(f"{study.source}: closing a loop needs at least one [[actuator]] and one [[sensor]]")
        self.study = study
        self.model = study.model()
        if not isinstance(controllers, dict) or not controllers:   # a list or one system failed deep inside
            raise StudyError(f"controllers = {brief(controllers)}: expected a non-empty dict {{name: K}} of "
                             "state-space controllers (u = -K y)")
        self.names = tuple(controllers)
        for name, K in controllers.items():
            check_controller(K, study, f"controller {name!r}")
        self.controllers = tuple(matrices(K) for K in controllers.values())
        self._responses = tuple(frequency_model(*K) for K in self.controllers)
        # the modal forms closed_loop_spectrum takes, with their state scalings (:func:`scaled_modal_form`'s
        # pairs; a static gain as (its matrix, None); None: dense route only)
        self._forms = tuple((r, balance(*K[:3], scaling=True)[3]) if isinstance(r, ModalResponse)
                            else ((K[3], None) if K[0].shape[0] == 0 else None)
                            for r, K in zip(self._responses, self.controllers))
        self._systems = tuple(ct.ss(*K) for K in self.controllers)
        self.certified = bool(certified)
        self.margin, self.with_nugap, self.peak = bool(margin), bool(nugap), bool(peak)
        self.disturbances = [d.at for d in study.disturbances] or None
        self.reference = plant(self.model)
        # what the measures depend on besides the point's plant (with it, the key of _EVALUATIONS)
        self._identity = array_key(*(M for K in self.controllers for M in K), *matrices(self.reference))

    @property
    def disturbance_names(self):
        return self.disturbance_labels()

    def disturbance_labels(self, over=()):
        """``"force at 0.45"`` for each disturbance force (the actuators' where the study has no disturbance).

        A force whose position is one of the parameters ``over`` (the axes of
        a grid) is labelled by that parameter: ``"force at disturbance.0.at"``.
        """
        group, items = (("disturbance", self.study.disturbances) if self.study.disturbances
                        else ("actuator", self.study.actuators))
        over = {re.sub(r"\[(\d+)\]", r".\1", str(n)) for n in over}
        labels = []
        for k, item in enumerate(items):
            moving = [p for p in (f"{group}.{k}.at", f"{group}.{k}.at.0", f"{group}.{k}.at.1") if p in over]
            labels.append(f"force at {' and '.join(moving)}" if moving else f"force at {item.at}")
        return labels

    def variables(self):
        """``{name: extra dims}`` of the results (see :func:`sawblade.grid.evaluate_grid`)."""
        out = {"stable": ("controller",), "spectral_abscissa": ("controller",),
               "h2_norm": ("controller", "disturbance"), "open_loop_abscissa": ()}
        if self.margin:
            out["stability_margin"] = ("controller",)
        if self.with_nugap:
            out["nugap"] = ()
        if self.peak:
            out.update(peak_gain=("controller", "disturbance"), peak_frequency=("controller", "disturbance"),
                       open_loop_peak_gain=("disturbance",), open_loop_peak_frequency=("disturbance",))
        return out

    def coords(self, over=()):
        """Coordinates of the extra dimensions; ``over``: the grid's parameters (see :meth:`disturbance_labels`)."""
        return {"controller": list(self.names), "disturbance": self.disturbance_labels(over)}

    def _model_at(self, point):
        """``(model, affine overrides, disturbance points)`` at a point.

        Affine parameters recombine the assembled matrices; disturbance
        positions (inputs of the generalised plant, not of the model) are read
        from the edited study without rebuilding the model; any other
        parameter rebuilds it.
        """
        affine = {k: v for k, v in point.items() if self.model.is_affine(k)}
        other = {k: v for k, v in point.items() if k not in affine}
        model, disturbances = self.model, self.disturbances
        if other:
            study = self.study
            for key, value in other.items():
                study = study.replace(key, value)
            disturbances = [d.at for d in study.disturbances] or None
            if any(not re.sub(r"\[(\d+)\]", r".\1", k).startswith("disturbance.") for k in other):
                model = study.model()
        return model, {model.parameter_key(k): v for k, v in affine.items()}, disturbances

    def evaluate(self, point, poles=False):
        """Every measure at one point.

        Parameters
        ----------
        point : dict
            ``{parameter: value}`` (SI).
        poles : bool
            Also return ``closed_loop_poles`` (a list over the controllers of
            complex arrays [1/s]).

        Returns
        -------
        dict
            ``stable`` (per controller), ``spectral_abscissa`` [1/s],
            ``h2_norm`` (per controller and disturbance [m/(N s^1/2)], ``inf``
            when unstable), ``stability_margin`` (``b(P, K)``, 0 when unstable),
            ``open_loop_abscissa`` [1/s] and ``nugap``; with ``peak``:
            ``peak_gain`` [m/N] and ``peak_frequency`` [rad/s] per controller and
            disturbance, and ``open_loop_peak_gain``, ``open_loop_peak_frequency``
            (``inf`` where the loop is unstable).

        Notes
        -----
        The measures depend only on the generalised plant's matrices at the point, the
        controllers, the design plant and the options: a point met again (a grid's
        design-point margins, the design point on several grids, speed 0 at either
        ``eta``) gets a copy of those computed before (:data:`_EVALUATIONS`), the same numbers.
        """
        from ..lti.statespace import matrices
        from ..plant import generalized_plant

        model, kw, disturbances = self._model_at(point)
        GP = generalized_plant(model, disturbances=disturbances, **kw)
        A, B, C, D = matrices(GP.system)
        sizes = (GP.exogenous, GP.controls, GP.performance, GP.measurements)
        options = (self.margin, self.with_nugap, self.peak, self.certified, bool(poles), sizes, self._identity)
        out = _EVALUATIONS.get(lambda *_: self._measures(A, B, C, D, sizes, poles), A, B, C, D, extra=options)
        return copy.deepcopy(out)

    def _measures(self, A, B, C, D, sizes, poles):
        """:meth:`evaluate`'s measures of the generalised plant ``(A, B, C, D)`` (``sizes``: its exogenous
        inputs, controls, performance outputs and measurements)."""
        import control as ct

        from ..lti.stability import is_stable
        from ..lti.frequency import frequency_model, scaled_modal_form
        from ..robust.nugap import nugap
        from ..robust.margin import stability_margin

        nw, nu, nz, ny = sizes
        forces, deflections = nw - ny, nz - nu
        P = ct.ss(A, B[:, nw:], C[nz:], D[nz:, nw:])
        # only the disturbance -> deflection channels are kept in the loop
        rows = np.r_[0:deflections, nz:nz + ny]
        cols = np.r_[0:forces, nw:B.shape[1]]
        loop = (A, B[:, cols], C[rows], D[np.ix_(rows, cols)], forces, deflections)
        # one eigendecomposition of the plant serves its frequency response, its peaks and every closed loop
        plant_form = scaled_modal_form(*loop[:4])
        if plant_form is not None:
            loop_plant, scale = plant_form
            plant_response = loop_plant.channel(np.arange(deflections, deflections + ny),
                                                np.arange(forces, forces + B.shape[1] - nw))
        else:
            plant_response = frequency_model(A, B[:, nw:], C[nz:], D[nz:, nw:])
        open_poles = plant_response.poles
        out = {"stable": [], "spectral_abscissa": [], "h2_norm": [], "open_loop_abscissa": float(np.max(open_poles.real))}
        if self.margin:
            out["stability_margin"] = []
        if poles:
            out["closed_loop_poles"] = []
        if self.peak:
            out.update(peak_gain=[], peak_frequency=[])
            stable_open = is_stable(open_poles)
            eigen = None if plant_form is None else (loop_plant.poles, scale[:, None] * loop_plant.vectors)
            peaks = [_peak(A, loop[1][:, [k]], loop[2][:deflections], stable_open, eigenvectors=eigen)
                     for k in range(forces)]
            out["open_loop_peak_gain"] = [g for g, _ in peaks]
            out["open_loop_peak_frequency"] = [w for _, w in peaks]
        for Kss, K_response, K_form in zip(self._systems, self._responses, self._forms):
            lam, stable, h2, dense, vectors = _closed_loop(loop, plant_form, Kss, K_form)
            out["stable"].append(stable)
            out["spectral_abscissa"].append(float(np.max(lam.real)))
            out["h2_norm"].append(h2)
            if self.margin:
                if not stable:
                    b = 0.0
                elif self.certified:
                    b = stability_margin(P, Kss, sign=-1)
                else:
                    b = _grid_margin(plant_response, K_response, lam)
                out["stability_margin"].append(float(b))
            if self.peak:
                peaks = [(math.inf, math.inf)] * forces
                if stable:   # certified on the dense loop; the modal loop's eigenvectors spare its eigensolver
                    Acl, Bcl, Ccl, Dcl, t = _dense_loop(loop, Kss) if dense is None else dense
                    eigen = None if vectors is None else (lam, vectors() / t[:, None])
                    peaks = [_peak(Acl, Bcl[:, [k]], Ccl, stable, Dcl[:, [k]], eigen) for k in range(forces)]
                out["peak_gain"].append([g for g, _ in peaks])
                out["peak_frequency"].append([w for _, w in peaks])
            if poles:
                out["closed_loop_poles"].append(lam[np.argsort(np.abs(lam), kind="stable")])
        if self.with_nugap:
            out["nugap"] = float(nugap(P, self.reference))
        return out

    def __call__(self, point):
        return self.evaluate(point)


#: a point's measures by the content of its generalised plant, the controllers, the design plant and the
#: options (:meth:`ClosedLoopEvaluator.evaluate`): the grids of one study share their design point
_EVALUATIONS = ArrayCache(256)


def check_controller(K, study, where):
    check_kind(where, K, "a state-space controller (control.StateSpace, u = -K y)", "ninputs", "noutputs", "dt")
    m, p = len(study.actuators), len(study.sensors)
    if K.ninputs != p or K.noutputs != m:
        raise StudyError(f"{where}: the controller has {K.ninputs} input(s) and {K.noutputs} output(s), but "
                         f"{study.source} has {p} sensor(s) and {m} actuator(s) (K maps the sensor outputs to the "
                         f"actuator commands)")
    if K.dt not in (0, None):
        raise StudyError(f"{where}: the controller must be continuous time (it has dt = {K.dt})")
