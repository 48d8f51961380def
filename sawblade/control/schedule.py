r"""Speed-scheduled controllers: observer-based designs on a grid of speeds, interpolated on the measured speed.

Form
----
The design plant is one realisation for every speed, ``G_s(c) = W2 G(c) W1 =
(A_s(c), B_s, C_s, 0)`` with ``A_s(c) = A_0 + c A_1 + c^2 A_2`` (the blade's
state matrix is polynomial in the band speed ``c``; ``B_s``, ``C_s`` and the
weights do not depend on it). At each grid speed ``c_i`` a design gives a
state-feedback gain ``F_i`` and an observer gain ``L_i`` in those
coordinates. Between grid speeds both are interpolated linearly on the
measured speed (held at the end values outside the grid), and

    x_hat' = A_s(c) x_hat + B_s u_s + L(c) (y_s - C_s x_hat),   u_s = -F(c) x_hat,

that is ``K_s(c) = (A_s(c) - B_s F(c) - L(c) C_s, L(c), F(c), 0)`` for
``u_s = -K_s y_s``, and the controller is ``K(c) = W1 K_s(c) W2`` (states
``[x_W2, x_hat, x_W1]``), for ``u = -K(c) y``. Its matrices are continuous in
``c`` and, on each interval between grid speeds, polynomial of degree
``max(deg A_s, 1)``: what the piecewise continuous-range test
(:mod:`sawblade.closedloop.scheduled`) needs. Raw ``(A, B, C, D)`` of
independent designs are never interpolated (their states are unrelated).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..blade import MAX_SPEED
from ..bounds import MAX_ENTRY, brief
from ..errors import StudyError
from ..lti.statespace import series_matrices, statespace

__all__ = ["ScheduledController", "RULE", "interpolation_weights"]

#: The keys of a schedule as :meth:`ScheduledController.to_dict` writes them (with ``"discrete"`` from
#: :func:`sawblade.control.discrete.export_json`), and of its design plant.
SCHEDULE_KEYS = ("on", "at", "rule", "design", "plant", "F", "L", "W1", "W2", "discrete")
PLANT_KEYS = ("A", "B", "C")
#: The interpolation rule, as written into exported files.
RULE = ("piecewise linear in the measured speed c between the grid speeds (for c_i <= c <= c_i+1: "
        "M(c) = (1 - s) M_i + s M_i+1 with s = (c - c_i) / (c_i+1 - c_i)), held at the first and last grid "
        "values outside the grid")


def interpolation_weights(speeds, speed):
    """``(i, s)`` of :data:`RULE`: the value at ``speed`` is ``(1 - s) M_i + s M_i+1`` (``s`` in [0, 1], held outside)."""
    c = np.asarray(speeds, dtype=float)
    i = int(np.clip(np.searchsorted(c, speed, side="right") - 1, 0, c.size - 2))
    return i, float(np.clip((speed - c[i]) / (c[i + 1] - c[i]), 0.0, 1.0))


def _array(value, where, ndim):
    """``value`` (nested lists) as a float array of ``ndim`` dimensions: numbers only (no text, no true or false,
    which numpy would read as numbers), finite and of magnitude at most :data:`~sawblade.bounds.MAX_ENTRY`."""
    try:
        out = np.array(value, dtype=float)
        entries = np.array(value, dtype=object).ravel() if out.ndim else np.array([value], dtype=object)
    except (TypeError, ValueError, OverflowError):
        raise StudyError(f"{where}: expected an array of numbers") from None
    if out.ndim != ndim or not np.all(np.isfinite(out)) or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in entries):
        raise StudyError(f"{where}: expected a finite {ndim}-dimensional array of numbers")
    if out.size and np.max(np.abs(out)) > MAX_ENTRY:
        raise StudyError(f"{where}: an entry {np.max(np.abs(out)):.6g} (allowed: finite numbers of magnitude at most "
                         f"{MAX_ENTRY:g})")
    return out


def _system(block, where):
    if block is None:
        return None
    if not isinstance(block, dict) or set(block) != {"A", "B", "C", "D"}:
        raise StudyError(f"{where}: expected {{\"A\", \"B\", \"C\", \"D\"}} or null")
    A, B, C, D = (np.zeros((0, 0)) if isinstance(block[k], list) and all(v == [] for v in block[k])  # no entries
                  else _array(block[k], f"{where}.{k}", 2) for k in "ABCD")
    n, (p, m) = A.shape[0], D.shape
    A, B, C = (x if x.size else np.zeros(shape) for x, shape in ((A, (n, n)), (B, (n, m)), (C, (p, n))))
    if A.shape != (n, n) or B.shape != (n, m) or C.shape != (p, n):
        raise StudyError(f"{where}: matrices of inconsistent sizes")
    return A, B, C, D


def _listed(system):
    return None if system is None else {k: np.asarray(M, dtype=float).tolist() for k, M in zip("ABCD", system)}


@dataclass(frozen=True, eq=False)
class ScheduledController:
    """An observer-based controller scheduled on the band speed (see the module notes).

    Attributes
    ----------
    speeds : ndarray
        Grid speeds ``c_i`` [m/s], strictly increasing, at least two.
    parts : tuple of ndarray
        ``(A_0, A_1[, A_2])`` of the design plant ``A_s(c) = sum c^k A_k`` [1/s per (m/s)^k].
    B, C : ndarray
        ``B_s`` (``n x m_s``) and ``C_s`` (``p_s x n``) of the design plant.
    F, L : ndarray
        Gains at the grid speeds: ``F[i]`` (``m_s x n``), ``L[i]`` (``n x p_s``).
    W1, W2 : tuple of ndarray or None
        ``(A, B, C, D)`` of the pre- and postcompensator (None: identity).
    design : str
        The kind designed at each grid speed.
    inputs, outputs : tuple of str
        Labels of the sensor outputs and actuator commands.
    """

    speeds: np.ndarray
    parts: tuple
    B: np.ndarray
    C: np.ndarray
    F: np.ndarray
    L: np.ndarray
    W1: tuple | None = None
    W2: tuple | None = None
    design: str = "lqg"
    inputs: tuple = ()
    outputs: tuple = ()

    def __post_init__(self):
        c = np.asarray(self.speeds, dtype=float)
        if (c.ndim != 1 or c.size < 2 or not np.all(np.isfinite(c)) or np.any(np.diff(c) <= 0) or np.any(c < 0)
                or np.any(c > MAX_SPEED)):
            raise StudyError(f"schedule.at = {brief(c.tolist())}: need at least two strictly increasing speeds in "
                             f"[0, {MAX_SPEED:g}] m/s (operation.speed's range)")
        n = self.B.shape[0]
        if (self.F.shape != (c.size, self.B.shape[1], n) or self.L.shape != (c.size, n, self.C.shape[0])
                or any(P.shape != (n, n) for P in self.parts) or not 1 <= len(self.parts) <= 3):
            raise StudyError(f"schedule: gains of {self.F.shape} and {self.L.shape} do not fit {c.size} speeds and a "
                             f"design plant of {n} states, {self.B.shape[1]} inputs and {self.C.shape[0]} outputs")

    @property
    def order(self):
        """States of ``K(c)``."""
        return int(sum(0 if W is None else W[0].shape[0] for W in (self.W1, self.W2)) + self.B.shape[0])

    @property
    def degree(self):
        """Degree of ``K(c)``'s matrices in ``c`` on each interval between grid speeds."""
        return max(len(self.parts) - 1, 1)

    def weights(self, speed):
        """``(i, s)``: the gains at ``speed`` are ``(1 - s) G_i + s G_i+1`` (:func:`interpolation_weights`)."""
        return interpolation_weights(self.speeds, speed)

    def gains(self, speed):
        """``(F(c), L(c))`` at a measured speed [m/s]."""
        i, s = self.weights(float(speed))
        return (1 - s) * self.F[i] + s * self.F[i + 1], (1 - s) * self.L[i] + s * self.L[i + 1]

    def matrices(self, speed):
        """``(A, B, C, D)`` of ``K(c)`` at a measured speed [m/s], for ``u = -K y``."""
        c = float(speed)
        if not math.isfinite(c):
            raise StudyError(f"speed = {speed!r}: the scheduled controller needs a finite speed")
        F, L = self.gains(c)
        A = sum(c ** k * P for k, P in enumerate(self.parts))
        system = (A - self.B @ F - L @ self.C, L, F, np.zeros((F.shape[0], L.shape[1])))
        if self.W2 is not None:
            system = series_matrices(system, self.W2)
        if self.W1 is not None:
            system = series_matrices(self.W1, system)
        return system

    def __call__(self, speed):
        """``K(c)`` as a ``control.StateSpace`` (continuous time, ``u = -K y``)."""
        labels = {}
        if self.inputs:
            labels["inputs"] = list(self.inputs)
        if self.outputs:
            labels["outputs"] = list(self.outputs)
        return statespace(*self.matrices(speed), **labels)

    def breakpoints(self, interval):
        """The ends of ``interval`` and the grid speeds inside it: ``K(c)`` is polynomial between neighbours."""
        a, b = (float(x) for x in interval)
        inside = [float(c) for c in self.speeds if a < c < b]
        return [a] + inside + [b]

    def to_dict(self):
        """JSON-ready: ``on``, ``at``, ``rule``, ``design``, ``plant`` (``A`` parts, ``B``, ``C``), ``F``, ``L``, ``W1``, ``W2``."""
        return {"on": "speed", "at": [float(c) for c in self.speeds], "rule": RULE, "design": self.design,
                "plant": {"A": [np.asarray(P).tolist() for P in self.parts], "B": self.B.tolist(),
                          "C": self.C.tolist()},
                "F": self.F.tolist(), "L": self.L.tolist(), "W1": _listed(self.W1), "W2": _listed(self.W2)}

    @classmethod
    def from_dict(cls, data, where="schedule", inputs=(), outputs=()):
        """The inverse of :meth:`to_dict`; StudyError naming what is wrong."""
        if not isinstance(data, dict):
            raise StudyError(f"{where}: expected a JSON object")
        missing = [k for k in ("on", "at", "plant", "F", "L") if k not in data]
        if missing:
            raise StudyError(f"{where}: {', '.join(missing)} missing")
        plant = data["plant"]
        for table, keys, name in ((data, SCHEDULE_KEYS, where), (plant, PLANT_KEYS, f"{where}.plant")):
            unknown = sorted(set(table) - set(keys)) if isinstance(table, dict) else ()
            if unknown:
                raise StudyError(f"{name}: unknown key {unknown[0]!r} (allowed: {', '.join(keys)})")
        if data["on"] != "speed":
            raise StudyError(f"{where}.on = {brief(data['on'])}: allowed value is 'speed'")
        if data.get("rule", RULE) != RULE:  # another rule would be read as this one
            raise StudyError(f"{where}.rule = {brief(data['rule'])}: expected the rule sawblade writes, {RULE!r}")
        if not isinstance(data.get("design", ""), str):
            raise StudyError(f"{where}.design = {brief(data['design'])}: expected a string (the kind designed)")
        if not isinstance(plant, dict) or not {"A", "B", "C"} <= set(plant):
            raise StudyError(f"{where}.plant: expected {{\"A\": [A_0, A_1, ...], \"B\", \"C\"}}")
        parts = _array(plant["A"], f"{where}.plant.A", 3)
        W1, W2 = (_system(data.get(k), f"{where}.{k}") for k in ("W1", "W2"))
        try:
            out = cls(speeds=_array(data["at"], f"{where}.at", 1), parts=tuple(parts),
                      B=_array(plant["B"], f"{where}.plant.B", 2), C=_array(plant["C"], f"{where}.plant.C", 2),
                      F=_array(data["F"], f"{where}.F", 3), L=_array(data["L"], f"{where}.L", 3), W1=W1, W2=W2,
                      design=str(data.get("design", "")), inputs=tuple(inputs), outputs=tuple(outputs))
        except StudyError as error:  # the checks of the form itself, named in the file ("K.json: schedule.at")
            raise StudyError(f"{where}: {error}".replace(f"{where}: schedule", where, 1)) from None
        D = out.matrices(out.speeds[0])[3]
        if inputs and D.shape[1] != len(inputs) or outputs and D.shape[0] != len(outputs):
            raise StudyError(f"{where}: the schedule maps {D.shape[1]} input(s) to {D.shape[0]} output(s), the "
                             f"controller {len(inputs)} to {len(outputs)}")
        return out
