"""H2 norms and vibration energy of the blade over a parameter, open and closed loop.

:func:`h2_curves` gives the H2 norm of the deflection at chosen points and
of the energy output of :func:`sawblade.plant.generalized_plant` per unit
disturbance force, open loop (``u = 0``) and closed (``u = -K y``), at each
value of one affine parameter (the model's matrices recombined, never
rebuilt). ``|z_E|^2 = q^T K q + q'^T M q'`` is twice the blade's energy, so
half the squared H2 norm of ``z_E`` is both the mean energy under a white
force of unit intensity and the time integral of the energy after a unit
impulse. :func:`h2_loops` does it for several loops at once, one plant
decomposition per value serving them all (for
:func:`sawblade.closedloop.limits.loop_limits`).
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import StudyError

__all__ = ["h2_curves", "h2_loops", "h2_by_column"]


def h2_curves(model, parameter, values, K=None, disturbances=None, performance=None, energy=True,
              progress=False, spectra=None):
    """H2 norms of the deflection and of the blade's energy over a parameter, open or closed loop.

    Parameters
    ----------
    model : ParametricSystem
        The blade with its actuators and sensors (a little damping: an
        undamped blade has no finite H2 norm).
    parameter : str
        An affine parameter (``load.0.value``, ``tension``...).
    values : array_like
        Its values [SI units].
    K : control.StateSpace, optional
        Controller for ``u = -K y``; None for the open loop (``u = 0``).
    disturbances : sequence of positions, optional
        Unit disturbance force points (default: the model's, as
        :func:`sawblade.plant.generalized_plant` chooses).
    performance : sequence of positions, optional
        Points whose deflection [m] is measured (default: the sensor points).
    energy : bool
        Also the energy output ``|z_E|^2 = q^T K q + q'^T M q'`` (twice the
        blade's kinetic plus strain energy).
    progress : bool or str
        A progress bar on stderr over the values (a string: its title).
    spectra : dict, optional
        Filled with ``{value: (A, eigenvalues, vectors, radius)}``: the loop's
        state matrix at each value and its eigendecomposition (the one the
        norms come from), for :func:`root_locus` and :func:`stability_limit`:
        ``vectors(columns)`` builds the eigenvectors of ``eigenvalues[columns]``
        (an index array) in the states of ``A`` (on demand: a basis change of
        ``O(n^2)`` a column); ``radius`` [1/s] bounds the distance of every
        eigenvalue of ``A`` from one of ``eigenvalues`` where the closed
        loop's modal route certified them
        (:func:`sawblade.closedloop.modal_loop.closed_loop_spectrum`), else None.

    Returns
    -------
    xarray.Dataset
        Over ``(parameter, disturbance)``: ``h2_deflection`` [m / (N s^1/2)],
        the H2 norm of the map from that disturbance force to the deflections
        at the performance points; with ``energy``, ``h2_energy`` [J^1/2 /
        (N s^1/2)] and ``mean_energy`` ``= h2_energy^2 / 2`` [J / (N^2 s)]:
        the mean blade energy under a white disturbance force of unit
        intensity, which is also the time integral of the energy after a unit
        impulse [J s / (N s)^2]. ``inf`` where the loop is unstable, NaN where
        the symmetric part of the stiffness is not positive definite (no
        energy norm). Attributes ``loop`` and ``stable`` (a list over the values).

    Notes
    -----
    At each value the plant (disturbances and commands to deflections,
    energy and measurements) is decomposed once, state-scaled; the open
    loop's norms come from its modal gramian, a closed loop's spectrum from
    the plant's and the controller's modal forms
    (:func:`sawblade.closedloop.modal_loop.closed_loop_spectrum`: repeated
    poles, such as two identical actuators', are separated there), certified
    by its residuals, and its norms from its modal gramian. Where that route
    does not certify the loop, or cannot decide its stability, the loop is
    assembled and decomposed densely (a Lyapunov solve where its eigenvectors
    are ill conditioned). ``tests/test_fast_paths.py`` compares the routes.
    """
    from ..progress import progress_bar

    key = model.parameter_key(parameter)
    bar = progress_bar(progress, f"H2 curves over {key}", np.asarray(values).size)
    try:
        return h2_loops(model, key, values, {"": K}, disturbances, performance, energy, bar.update,
                         {"": spectra})[""]
    finally:
        bar.close()


def h2_loops(model, key, values, loops, disturbances, performance, energy, tick, spectra, pool_map=map):
    """:func:`h2_curves` of several loops ``{name: K}`` at once: one plant decomposition per value serves them all.

    At each value the plant (inputs ``[w; u]``, outputs ``[z; y]``) is
    decomposed once; its modal form gives the open loop's norms and, through
    :func:`sawblade.closedloop.modal_loop.closed_loop_spectrum` (with the
    controller's modal form, made once), each closed loop's spectrum,
    eigenvectors and norms. A closed loop that route does not certify (or
    whose stability it cannot decide: a pole within its error radius of the
    imaginary axis) is assembled and decomposed densely, as is every loop
    where the plant's eigenvectors are ill conditioned.

    Parameters
    ----------
    model : ParametricSystem
        As :func:`h2_curves`.
    key : str
        The parameter's model key (:meth:`ParametricSystem.parameter_key`).
    values : array_like
        Its values [SI units].
    loops : dict
        ``{name: K}``, ``K`` None for the open loop.
    disturbances, performance, energy
        As :func:`h2_curves`.
    tick : callable
        Called with 1 after each value (a progress bar's ``update``).
    spectra : dict
        ``{name: dict or None}``: each dict filled as :func:`h2_curves` fills its ``spectra``.
    pool_map : callable
        Maps a function over the values (a thread pool's ``map``: the values are independent).

    Returns
    -------
    dict
        ``{name: xarray.Dataset}``, each as :func:`h2_curves` returns.
    """
    import xarray as xr

    from ..sweep import parameter_info

    values = np.asarray(values, dtype=float)
    forms = {name: None if K is None else _controller_form(K) for name, K in loops.items()}

    def at(value):
        rows = _h2_point(model, key, float(value), loops, forms, disturbances, performance, energy, spectra)
        tick(1)
        return rows

    points = list(pool_map(at, values))
    units, long_name = parameter_info(model, key)
    dims = (key, "disturbance")
    out = {}
    for name, K in loops.items():
        deflection = [p[name][0] for p in points]
        energies = [p[name][1] for p in points]
        stable = [p[name][2] for p in points]
        coords = {key: (key, values, {"units": units, "long_name": long_name}),
                  "disturbance": ("disturbance", np.arange(len(deflection[0]) if deflection else 0))}
        data = {"h2_deflection": (dims, np.array(deflection, dtype=float),
                                  {"units": "m/(N s^0.5)", "long_name": "H2 norm, disturbance to deflection"})}
        if energy:
            e = np.array(energies, dtype=float)
            data["h2_energy"] = (dims, e, {"units": "J^0.5/(N s^0.5)", "long_name": "H2 norm, disturbance to energy"})
            data["mean_energy"] = (dims, 0.5 * e**2, {"units": "J/(N^2 s)",
                                                      "long_name": "mean energy per unit white-force intensity"})
        out[name] = xr.Dataset(data, coords=coords, attrs={"parameter": key, "loop": "open" if K is None else "closed",
                                                           "stable": [int(s) for s in stable]})
    return out


def _controller_form(K):
    """``(modal form, t)`` of a controller for :func:`closed_loop_spectrum` (its states ``t * (V z)``); a static
    gain as ``(D, None)``; None where its eigenvectors are ill conditioned (the dense route then)."""
    from ..lti.frequency import scaled_modal_form
    from ..lti.statespace import matrices
    from .modal_loop import MAX_CONDITION

    Ak, Bk, Ck, Dk = matrices(K, "K")
    return (Dk, None) if Ak.shape[0] == 0 else scaled_modal_form(Ak, Bk, Ck, Dk, MAX_CONDITION)


def _h2_point(model, key, value, loops, forms, disturbances, performance, energy, spectra):
    """``{name: (deflection norms, energy norms, stable)}`` of every loop at one value (see :func:`h2_loops`)."""
    from ..lti.frequency import scaled_modal_form
    from ..lti.loops import lft_matrices
    from ..lti.statespace import matrices
    from ..plant import generalized_plant
    from .modal_loop import EPS, MAX_CONDITION, closed_loop_spectrum, gramian_norms

    point = {key: value}
    try:
        GP = generalized_plant(model, disturbances=disturbances, performance=performance, energy=energy, **point)
        with_energy = energy
    except StudyError:
        GP = generalized_plant(model, disturbances=disturbances, performance=performance, **point)
        with_energy = False
    ny, nu = GP.measurements, GP.controls
    nw, nzw = GP.exogenous, GP.performance
    nd = nw - ny
    nz = nzw - nu - (2 * model.size if with_energy else 0)
    edges = [0, nz] + ([nz + 2 * model.size] if with_energy else [])
    A, B, C, D = matrices(GP.system)
    # the plant from [w; u] to [z; y] (noise inputs and weighted commands left out), decomposed once; scaled on
    # its deflections and measurements (not the energy rows): the realisation a robustness grid's point over
    # the same parameter decomposes (ClosedLoopEvaluator), whose decomposition then serves here
    cols, rows = np.r_[0:nd, nw:nw + nu], np.r_[0:edges[-1], nzw:nzw + ny]
    balanced = np.r_[0:nz, edges[-1]:edges[-1] + ny]
    plant = scaled_modal_form(A, B[:, cols], C[rows], D[np.ix_(rows, cols)], MAX_CONDITION, balanced_rows=balanced)
    out = {}

    def norms_of(lam, Bt, CV, perturbation):
        """The norms of each output block, or None where a modal gramian's terms cancel beyond its budget."""
        norms = [gramian_norms(lam, Bt, CV[edges[j]:edges[j + 1]], perturbation) for j in range(len(edges) - 1)]
        return None if any(block is None for block in norms) else norms

    def record(name, lam, vectors, state_matrix, norms, radius=None):
        if spectra.get(name) is not None:
            spectra[name][value] = (state_matrix, lam, vectors, radius)
        stable = bool(lam.size == 0 or np.max(lam.real) < 0.0)
        if stable and norms is None:
            return None
        if stable:
            row_d = list(norms[0])
            row_e = list(norms[1]) if with_energy else [math.nan] * nd
        else:
            row_d = [math.inf] * nd
            row_e = [math.inf if with_energy else math.nan] * nd
        out[name] = (row_d, row_e, stable)
        return out[name]

    for name, K in loops.items():
        if K is None:
            if plant is not None:
                modal, t = plant
                lam = modal.poles
                Bt, CV = modal.Bt[:, :nd], modal.Ct[:edges[-1]]
                if record(name, lam, _scaled_columns(t, modal.vectors), A,
                          norms_of(lam, Bt, CV, EPS * modal.condition) if np.max(lam.real) < 0 else []):
                    continue
            Ac, Bc, Cc = A, B, C
        else:
            Acl, Bcl, Ccl, _ = lft_matrices(A, B, C, D, nw, nzw, K, -1)
            form = forms[name]
            loop = None
            if plant is not None and form is not None:
                loop = closed_loop_spectrum(plant[0], form[0], nd, edges[-1], sign=-1)
            if loop is not None and np.all(np.abs(loop.poles.real) > loop.radius):
                lam, X = loop.poles, loop.X
                norms = []
                if np.max(lam.real) < 0:   # (as on the dense route, of the strictly proper part)
                    import scipy.linalg

                    Bt = scipy.linalg.lu_solve(loop.lu, loop.B.astype(complex), check_finite=False)
                    norms = norms_of(lam, Bt, loop.C @ X, loop.perturbation)
                if record(name, lam, _loop_columns(plant, form, X), Acl, norms, loop.radius):
                    continue
            Ac, Bc, Cc = Acl, Bcl, Ccl
        # the dense route: one eigendecomposition (of the state-scaled loop) decides stability and gives the norms
        blocks = [Cc[edges[j]:edges[j + 1]] for j in range(len(edges) - 1)]
        modal = _balanced_eig(Ac, Bc[:, :nd], blocks)
        lam = modal[0]
        norms = h2_by_column(Ac, Bc[:, :nd], blocks, modal) if lam.size == 0 or np.max(lam.real) < 0 else []
        record(name, lam, _scaled_columns(modal[5], modal[1]), Ac, norms)
    return out


def _scaled_columns(t, V):
    """``columns -> (t V)[:, columns]``: eigenvectors ``V`` of a state-scaled matrix (``T^-1 A T``, ``t`` the
    diagonal of ``T``) in the states of ``A``, built on demand."""
    return lambda columns: t[:, None] * V[:, columns]


def _loop_columns(plant, form, X):
    """``columns -> ...``: the eigenvectors ``X[:, columns]`` of a closed loop in the modal coordinates of
    plant and controller (``plant = (modal form, t)``, ``form`` the controller's, ``t`` None for a static gain)
    in the loop's states, built on demand."""
    from .modal_loop import state_vectors

    return lambda columns: state_vectors(plant, form, X[:, columns])


def _balanced_eig(A, B, blocks):
    """``(lam, V, Ab, Bb, Cb, t)``: eigenvalues and vectors of the state-scaled ``(A, B, [blocks])``
    (``Ab = T^-1 A T``, ``t`` the diagonal of ``T``)."""
    from ..lti.cache import eigendecomposition
    from ..lti.scaling import balance

    Ab, Bb, Cb, t = balance(A, B, np.vstack(blocks), scaling=True)
    lam, V = eigendecomposition(Ab)
    return lam, V, Ab, Bb, Cb, t


def h2_by_column(A, B, blocks, modal=None):
    """H2 norms of ``(A, b_k, C_j)`` for every column ``b_k`` of ``B`` and output block ``C_j`` (``inf`` where
    ``A`` is not stable).

    From the modal gramian of one eigendecomposition of the (state-scaled)
    loop where its eigenvectors are well conditioned and its terms do not
    cancel beyond its budget (:func:`sawblade.closedloop.modal_loop.gramian_norms`;
    one factorisation of them serves every block); else one controllability
    gramian per column serves every output block
    (``||C_j (sI - A)^-1 b_k||_2^2 = trace(C_j W_k C_j^T)``), on a
    TB01ID-balanced realisation. The tests check both against
    :func:`sawblade.lti.norms.h2_norm`.

    Returns
    -------
    ndarray, shape (len(blocks), columns)
    """
    import scipy.linalg

    from ..lti.scaling import balance
    from ..closedloop.modal_loop import EPS, MAX_CONDITION, gramian_norms
    from ..lti.frequency import conditioned_lu
    from ..lti.norms import ContinuousLyapunov

    C = np.vstack(blocks)
    edges = np.cumsum([0] + [block.shape[0] for block in blocks])
    lam, V, Ab, Bb, Cb = (_balanced_eig(A, B, blocks) if modal is None else modal)[:5]
    if lam.size and not np.max(lam.real) < 0.0:
        return np.full((len(blocks), B.shape[1]), math.inf)
    factored = conditioned_lu(V, MAX_CONDITION)
    if factored is not None:
        Bt = scipy.linalg.lu_solve(factored[0], Bb.astype(complex), check_finite=False)
        CV = Cb @ V
        norms = [gramian_norms(lam, Bt, CV[edges[j]:edges[j + 1]], EPS / factored[1]) for j in range(len(blocks))]
        if all(block is not None for block in norms):   # (else the terms cancel beyond the budget: Lyapunov)
            return np.array(norms)
    # (on the balanced states as given: the modal transform would lose what the modal sum lost)
    A, B, C = balance(A, B, C, method="tb01id")
    out = np.empty((len(blocks), B.shape[1]))
    lyapunov = ContinuousLyapunov(A)    # one Schur form for every column (solve_continuous_lyapunov's numbers)
    for k in range(B.shape[1]):
        W = lyapunov.solve(-np.outer(B[:, k], B[:, k]))
        W = 0.5 * (W + W.T)
        row = 0
        for j, block in enumerate(blocks):
            Cj = C[row:row + block.shape[0]]
            row += block.shape[0]
            out[j, k] = math.sqrt(max(float(np.einsum("ij,jk,ik->", Cj, W, Cj)), 0.0))
    return out
