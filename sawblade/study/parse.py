"""Study files: TOML to a validated, frozen :class:`Study`.

A study file (``../shared/CONFIG.md``) describes a blade, its loads, actuators,
sensors and disturbances, a controller and what ``sawblade run`` computes.
:func:`load_study` reads one into a :class:`Study`: every key is checked, so a
typo is an error naming the key and the file, never silently ignored; every
value with a dimension may be a unit string (``"0.9 mm"``), converted to SI;
and out-of-range values fail in the dataclasses of :mod:`sawblade.blade`,
whose messages name the key, the value and the allowed range.

A :class:`Study` keeps the raw table it was read from, so that
:meth:`Study.replace` can change one value and read the table again with
every check.
"""

from __future__ import annotations

import copy
import dataclasses
import difflib
import functools
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

from ..blade import (BASES, BLADE_MODELS, LOAD_KINDS, Actuator, Blade, Damping, Discretisation, Disturbance, Guide,
                     Load, Material, Operation, Sensor, Stress, check_range, end_kinds)
from ..bounds import MAX_COUNT, MAX_GRID_POINTS, MAX_LIST, MAX_PLATE_TERMS, MAX_TERMS, brief
from ..errors import StudyError
from ..units import to_si, to_si_any, unit_label
from .read import check_depth, read_toml
from .tables import array_tables as _items, check_keys as _check_keys, number_of as _number, pair_of as _pair
from .tables import controller_names, flag_of as _flag, section_table as _table, string_of as _string
from .tables import overflow_message
from .controllers import check_operating_points, parse_controllers
from .parameters import check_acting
from .ramp import parse_ramp_table
from .supports import END_UNITS, parse_ends, parse_guide
from .placement import placement_settings
from .spec import (BLADE_UNITS, KEYS, MATERIAL_UNITS, OPERATION_ALIASES, OPERATION_UNITS,
                   PLATE_EDGES, SECTIONS, STRESS_KEYS, TRANSDUCER_UNITS, Analysis, ConvergeSpec,
                   FrequencyResponseSpec, GridSpec, LimitSpec, RampSpec, Robustness, SweepSpec, SynthesisSpec, integer,
                   check_actuator_keys, check_limit_over, check_limit_range, check_limit_search, load_unit,
                   transducer_unit)

__all__ = ["Study", "load_study", "parse_study", "tension_si"]


@dataclass(frozen=True)
class Study:
    """A validated study file, in SI units.

    Attributes
    ----------
    source : str
        Where it was read from (a path, or ``"<study>"``), used in messages.
    blade : Blade
        Geometry and material.
    operation : Operation
        Operating point.
    discretisation : Discretisation
        Basis and number of terms (plates: ``terms = (terms_x, terms_y)``).
    loads, actuators, sensors, disturbances : tuple
        :class:`~sawblade.blade.Load`, :class:`~sawblade.blade.Actuator`,
        :class:`~sawblade.blade.Sensor`, :class:`~sawblade.blade.Disturbance`,
        named ``load[0]``, ``actuator[0]``... in messages.
    guides : tuple of dict
        ``[[guide]]`` tables (plates only), lengths in m.
    ends : tuple of End
        ``[[end]]`` conditions (:class:`~sawblade.blade.End`); pinned where none is given.
    controller : dict or None
        The ``[controller]`` table as written (with ``[[controller]]`` arrays:
        the first).
    controllers : tuple of dict
        Every controller table, each with its ``name`` (default: its kind).
    analysis : Analysis
        What ``sawblade run`` computes.
    robustness : Robustness or None
        The ``[robustness]`` studies ``sawblade run`` computes.
    ramp : RampSpec or None
        The ``[ramp]`` (start-up) ``sawblade run`` simulates.
    data : dict
        The raw table, for :meth:`replace`.
    """

    source: str
    blade: Blade
    operation: Operation
    discretisation: Discretisation
    loads: tuple = ()
    actuators: tuple = ()
    sensors: tuple = ()
    disturbances: tuple = ()
    guides: tuple = ()
    ends: tuple = ()
    stress: Stress = field(default_factory=Stress)
    damping: Damping = field(default_factory=Damping)
    controller: dict | None = None
    controllers: tuple = ()
    analysis: Analysis = field(default_factory=Analysis)
    robustness: Robustness | None = None
    ramp: RampSpec | None = None
    data: dict = field(default_factory=dict, repr=False)

    @property
    def material(self):
        """The blade's :class:`~sawblade.blade.Material`."""
        return self.blade.material

    @property
    def is_plate(self):
        """True for ``blade.model = "plate"``."""
        return self.blade.model == "plate"

    # -- the model --------------------------------------------------------
    def model(self, *, discretisation=None, terms=None, basis=None, breakpoints=()):
        """The :class:`~sawblade.model.ParametricSystem` of this study.

        Parameters
        ----------
        discretisation : Discretisation, optional
            Replaces the study's discretisation.
        terms : int, optional
            Number of terms (overrides ``discretisation``'s).
        basis : {"polynomial", "sine"}, optional
            Basis family (overrides ``discretisation``'s).
        breakpoints : sequence of float
            Extra element ends for the polynomial basis [m].

        The study's own model (no argument) is built once (models are immutable); copies and pickles drop it.
        """
        import numpy as np

        own = discretisation is None and terms is None and basis is None and not tuple(breakpoints)
        if own and "_own_model" in self.__dict__:
            return self.__dict__["_own_model"]
        disc = self.discretisation if discretisation is None else discretisation
        if terms is not None or basis is not None:
            disc = Discretisation(basis=disc.basis if basis is None else basis,
                                  terms=disc.terms if terms is None else terms)
        try:  # magnitudes no double can hold (a span of 1e300 m) fail here, named
            with np.errstate(over="raise"):
                model = self._build(disc, breakpoints)
        except StudyError as error:  # a StudyError is a ValueError: already named, pass it on
            raise StudyError(str(error) if str(error).startswith(self.source) else f"{self.source}: {error}") from None
        except (ValueError, OverflowError, ZeroDivisionError, FloatingPointError) as error:
            raise StudyError(f"{self.source}: {overflow_message(self.data, error)}") from None
        if own:
            object.__setattr__(self, "_own_model", model)
        return model

    def __getstate__(self):
        return {k: v for k, v in self.__dict__.items() if k != "_own_model"}

    def _build(self, disc, breakpoints):
        from ..model import build_model

        # responses are evaluated at the disturbance points: element ends there
        observed = tuple(d.at[0] if isinstance(d.at, tuple) else d.at for d in self.disturbances)
        if self.is_plate:
            from ..plate import PlateSystem

            guides = tuple(Guide(name=f"guide[{k}]", **g) for k, g in enumerate(self.guides))
            return PlateSystem(self.blade, self.operation, self.loads, self.actuators, self.sensors, disc,
                               breakpoints, guides, self.stress, damping=self.damping, observed=observed,
                               ends=self.ends)
        return build_model(self.blade, self.operation, self.loads, self.actuators, self.sensors, disc,
                           breakpoints=breakpoints, damping=self.damping, observed=observed, ends=self.ends)

    # -- parameters -------------------------------------------------------
    def numeric_parameters(self):
        """Every dotted path :meth:`replace` accepts with a number.

        ``speed``, ``tension``, ``eta`` and ``xi`` (also as ``operation.*``),
        the blade's dimensions and material, ``discretisation.terms`` (beams and
        strings), and for each item ``K``: ``load.K.value``, ``load.K.at`` or
        ``load.K.region.0``/``.1``, ``actuator.K.at``, ``sensor.K.at``,
        ``disturbance.K.at``, ``guide.K.at``... (plates: ``at.0``/``at.1``),
        and ``end.K.k_T``, ``end.K.k_R`` where an elastic end gives them (finite).

        Returns
        -------
        list of str
        """
        names = list(OPERATION_ALIASES)
        names += [f"operation.{k}" for k in OPERATION_UNITS]
        names += [f"blade.{k}" for k in BLADE_UNITS]
        names += [f"material.{k}" for k in MATERIAL_UNITS]
        if isinstance(self.discretisation.terms, int):
            names.append("discretisation.terms")
        for k, load in enumerate(self.loads):
            names.append(f"load.{k}.value")
            if load.at is not None:
                names += _position_paths(f"load.{k}.at", load.at)
            elif load.region is not None:
                names += [f"load.{k}.region.0", f"load.{k}.region.1"]
        for group, items in (("actuator", self.actuators), ("sensor", self.sensors),
                             ("disturbance", self.disturbances)):
            for k, item in enumerate(items):
                names += _position_paths(f"{group}.{k}.at", item.at)
        if self.is_plate:
            names += [f"stress.{k}" for k in STRESS_KEYS]
        for k, guide in enumerate(self.guides):
            names.append(f"guide.{k}.at")
            if "length" in guide:
                names.append(f"guide.{k}.length")
            if "pad" in guide:
                names += [f"guide.{k}.pad.0", f"guide.{k}.pad.1"]
            if "stiffness" in guide:
                names.append(f"guide.{k}.stiffness")
            if "k_R" in guide:
                names.append(f"guide.{k}.k_R")
        for k, table in enumerate(self.data.get("end", []) if self.ends else []):
            names += [f"end.{k}.{key}" for key in END_UNITS
                      if key in table and math.isfinite(getattr(self.ends[k], key))]
        return names

    def parameter_units(self, path):
        """SI unit of a numeric parameter, for labels and unit strings.

        Parameters
        ----------
        path : str
            A name from :meth:`numeric_parameters` (``load[0].value`` also works).

        Returns
        -------
        str
            For instance ``"m/s"`` for ``speed``, ``"N/m"`` for a point spring's
            ``load.K.value``, ``"1"`` for dimensionless ones.
        """
        parts = self._resolve(path).split(".")
        section = parts[0]
        if section == "operation":
            return OPERATION_UNITS[parts[1]]
        if section == "blade":
            return BLADE_UNITS[parts[1]]
        if section == "material":
            return MATERIAL_UNITS[parts[1]]
        if section == "discretisation":
            return "1"
        if section == "load" and parts[2] == "value":
            return self.loads[int(parts[1])].unit(self.is_plate)
        if section == "guide" and parts[2] == "stiffness":
            return "N/m**3"
        if section == "guide" and parts[2] == "k_R":
            return "N*m/rad"
        if section == "end":
            return END_UNITS[parts[2]]
        if section == "stress":
            return "N/m"
        return "m"

    def value(self, path):
        """Current SI value of a numeric parameter (see :meth:`numeric_parameters`)."""
        parts = self._resolve(path).split(".")
        section = parts[0]
        if section == "operation":
            return getattr(self.operation, parts[1])
        if section == "blade":
            return getattr(self.blade, parts[1])
        if section == "material":
            return getattr(self.material, parts[1])
        if section == "discretisation":
            return self.discretisation.terms
        if section == "stress":
            return getattr(self.stress, parts[1])
        if section == "guide":
            item = self.guides[int(parts[1])][parts[2]]
        elif section == "end":
            item = getattr(self.ends[int(parts[1])], parts[2])
        else:
            group = {"load": self.loads, "actuator": self.actuators, "sensor": self.sensors,
                     "disturbance": self.disturbances}[section]
            item = getattr(group[int(parts[1])], parts[2])
        return item[int(parts[3])] if len(parts) > 3 else item

    def replace(self, path, value):
        """A new study with one numeric value changed, every check run again.

        Parameters
        ----------
        path : str
            A name from :meth:`numeric_parameters`: ``"speed"``, ``"blade.thickness"``,
            ``"load.0.value"`` (or ``"load[0].value"``)...
        value : float or str
            The new value, SI or a unit string (``"30 m/s"``).

        Returns
        -------
        Study

        Raises
        ------
        StudyError
            For an unknown path, or a value the study file would reject.
        """
        return parse_study(self._edited(path, value), self.source)

    def canonical(self, path, option=None):
        """The full dotted path a parameter name stands for: ``speed`` and ``load[0].value`` give
        ``operation.speed`` and ``load.0.value`` (a :class:`StudyError` for an unknown name, after ``option``)."""
        return self._resolve(path, option)

    def check_values(self, path, values, name=None):
        """Raise :class:`StudyError` unless the study file accepts every one of ``values`` for ``path``.

        Each parameter's accepted values form an interval (a range, or a half-line bounded by the
        positions on the blade), so the smallest and the largest value are checked with every
        check of the study file; ``discretisation.terms`` must also be whole numbers.

        Parameters
        ----------
        path : str
            A name from :meth:`numeric_parameters`.
        values : sequence of float
            Its values (SI), at most :data:`~sawblade.bounds.MAX_COUNT` of them.
        name : str, optional
            What the values were given as (``"--over speed=0:60:61"``), to start the message.
        """
        import numpy as np

        key = self._resolve(path, name)
        label = name or key
        values = np.asarray(values, dtype=float).ravel()
        if values.size > MAX_COUNT:
            raise StudyError(f"{label}: {values.size} values; allowed: at most {MAX_COUNT}")
        if values.size == 0 or not np.all(np.isfinite(values)):
            raise StudyError(f"{label}: expected finite numbers")
        if key == "discretisation.terms" and not np.all(values == np.round(values)):
            raise StudyError(f"{label}: discretisation.terms takes whole numbers (allowed range is [1, {MAX_TERMS}])")
        for value in sorted({float(values.min()), float(values.max())}):
            try:
                _parse_core(self._edited(key, value, drop_analysis=True), self.source)
            except StudyError as error:
                raise StudyError(f"{label}: {error}") from None
        return key

    def _edited(self, path, value, drop_analysis=False):
        key = self._resolve(path)
        if isinstance(value, bool) or not isinstance(value, (int, float, str)):
            raise StudyError(f"{key} = {value!r}: expected a number")
        if key == "discretisation.terms" and isinstance(value, float) and value.is_integer():
            value = int(value)
        data = copy.deepcopy(self.data)
        if drop_analysis:
            data.pop("analysis", None)
        parts = key.split(".")
        node = data
        for part in parts[:-1]:
            node = node[int(part)] if isinstance(node, list) else node.setdefault(part, {})
        if isinstance(node, list):
            node[int(parts[-1])] = value
        else:
            node[parts[-1]] = value
        return data

    def _resolve(self, path, option=None):
        if not isinstance(path, str):
            raise StudyError(f"{path!r}: a parameter is named by a dotted path such as 'speed'")
        key = re.sub(r"\[(\d+)\]", r".\1", path.strip())
        if key in OPERATION_ALIASES:
            key = f"operation.{key}"
        if key not in self.numeric_parameters():
            allowed = ", ".join(self.numeric_parameters())
            start = f"{option}: " if option else ""
            raise StudyError(f"{start}unknown parameter {path!r} (numeric parameters: {allowed})")
        return key
def _position_paths(prefix, at):
    if isinstance(at, tuple):
        return [f"{prefix}.{i}" for i in range(len(at))]
    return [prefix]


# -- reading ------------------------------------------------------------------
def load_study(path):
    """Read a study file.

    Parameters
    ----------
    path : str or pathlib.Path
        A TOML file (``../shared/CONFIG.md``).

    Returns
    -------
    Study

    Raises
    ------
    StudyError
        If the file cannot be read, is not valid TOML, or fails any check; the
        message names the file and the key (or line).
    """
    data = read_toml(path)   # first: it refuses a path that is not one
    path = Path(path)
    if "campaign" in data:
        raise StudyError(f"{path}: a [campaign] file lists studies to run into one report; use "
                         "'sawblade run' on it (or load each study file it lists)")
    return parse_study(data, source=str(path))


def parse_study(data, source="<study>"):
    """Validate a study table (as from ``tomllib``) into a :class:`Study`.

    Parameters
    ----------
    data : dict
        The study file's table; plain numbers are SI, strings with units are
        converted.
    source : str
        Where it came from, named in messages.

    Returns
    -------
    Study

    Raises
    ------
    StudyError
        ``"SOURCE: KEY ..."``, naming the first problem found.
    """
    try:
        if not isinstance(data, dict):
            raise StudyError(f"expected a table of sections, got {type(data).__name__}")
        check_depth(data)
        data = _plain(data)
        core = _parse_core(data, source)
        analysis = _parse_analysis(data.get("analysis", {}), core)
        robustness = _parse_robustness(data["robustness"], core) if "robustness" in data else None
        ramp = parse_ramp_table(data["ramp"], core) if "ramp" in data else None
        study = dataclasses.replace(core, analysis=analysis, robustness=robustness, ramp=ramp)
        placement_settings(study)
        check_operating_points(study)
        return study
    except StudyError as error:
        raise StudyError(f"{source}: {error}") from None


def _plain(value):
    """A deep copy with tuples as lists, so that :meth:`Study.replace` can edit it."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return copy.deepcopy(value)


def _position(table, name, blade, required=True):
    """``at`` in m: a number along the span, or ``[x, y]`` on a plate."""
    if "at" not in table:
        if required:
            raise StudyError(f"{name}.at: missing (required)")
        return None
    value = table["at"]
    if blade.model == "plate":
        if not isinstance(value, list):
            raise StudyError(f"{name}.at = {value!r}: plates take a point as [x, y] (m)")
        return _pair(table, name, "at", "m")
    if isinstance(value, list):
        raise StudyError(f"{name}.at = {value!r}: expected a number, the position x along the span (m)"
                         f" ([x, y] is for plates)")
    return to_si(value, "m", f"{name}.at")


def tension_si(value, key, blade):
    """A tension [N]: a force, or a stress [Pa] times the cross-section ``width * thickness``."""
    value, unit = to_si_any(value, ("N", "Pa"), key)
    return value * blade.width * blade.thickness if unit == "Pa" else value


def _check_point(name, at, blade):
    """Actuators, sensors, disturbances: on the blade, supports included."""
    if isinstance(at, tuple):
        check_range(f"{name}.at[0]", at[0], 0.0, blade.span)
        check_range(f"{name}.at[1]", at[1], 0.0, blade.width)
    else:
        check_range(f"{name}.at", at, 0.0, blade.span)


def _construct(cls, **kwargs):
    """``cls(**kwargs)``: the dataclasses check their own ranges."""
    return cls(**kwargs)


def _parse_core(data, source):
    """Everything but ``[analysis]``."""
    _check_keys_sections(data)

    table = _table(data.get("material", {}), "material", KEYS["material"])
    material = Material(**{k: _number(table, "material", k, u) for k, u in MATERIAL_UNITS.items() if k in table})

    if "blade" not in data:
        raise StudyError("missing section [blade] (with span, width and thickness)")
    table = _table(data["blade"], "blade", KEYS["blade"])
    model = _string(table, "blade", "model", "beam")
    if model not in BLADE_MODELS:
        raise StudyError(f"blade.model = {model!r}: allowed values are {', '.join(map(repr, BLADE_MODELS))}")
    sizes = {k: _number(table, "blade", k, u) for k, u in BLADE_UNITS.items()}
    blade = Blade(model=model, material=material, **sizes)
    plate = model == "plate"

    table = _table(data.get("operation", {}), "operation", KEYS["operation"])
    values = {k: _number(table, "operation", k, u) for k, u in OPERATION_UNITS.items() if k in table and k != "tension"}
    if "tension" in table:
        values["tension"] = tension_si(table["tension"], "operation.tension", blade)
    operation = Operation(**values)

    discretisation = _parse_discretisation(_table(data.get("discretisation", {}), "discretisation",
                                                               KEYS["discretisation"]), plate)

    ends = parse_ends(_items(data, "end"), blade)
    kinds = end_kinds(ends, model, blade.span)[0]
    loads = tuple(_parse_load(label, table, blade, kinds) for label, table in _items(data, "load"))

    actuators, sensors, disturbances = [], [], []
    for group, cls, key, out in (("actuator", Actuator, "model", actuators), ("sensor", Sensor, "measures", sensors),
                                 ("disturbance", Disturbance, "kind", disturbances)):
        for label, table in _items(data, group):
            if group == "actuator":
                check_actuator_keys(label, table)
            at = _position(table, label, blade)
            _check_point(label, at, blade)
            kwargs = {"at": at, "name": label}
            if key in table:
                kwargs[key] = _string(table, label, key)
            for extra, unit in TRANSDUCER_UNITS.get(group, {}).items():
                if extra in table:
                    if unit == "text":
                        kwargs[extra] = _string(table, label, extra)
                    elif table[extra] == "inf" or isinstance(table[extra], float) and not math.isfinite(table[extra]):
                        kwargs[extra] = float(table[extra])  # inf: none (a limit), ideal (a bandwidth); checked there
                    else:
                        kwargs[extra] = to_si(table[extra], transducer_unit(unit, table), f"{label}.{extra}")
            out.append(_construct(cls, **kwargs))

    guides = tuple(parse_guide(label, table, blade) for label, table in _items(data, "guide"))
    for k, guide in enumerate(guides):
        for j in range(k):
            if abs(guide["at"] - guides[j]["at"]) <= 1e-9 * blade.span:
                raise StudyError(f"guide[{k}].at = {guide['at']:g}: guide[{j}] is already there (guides need distinct "
                                 "positions)")

    stress = Stress()
    if "stress" in data:
        if not plate:
            raise StudyError(f"[stress]: in-plane stress fields need blade.model = 'plate' (this is {model!r})")
        table = _table(data["stress"], "stress", KEYS["stress"])
        kwargs = {k: _number(table, "stress", k, "N/m") for k in STRESS_KEYS if k in table}
        if "profile" in table:
            points = table["profile"]
            if not isinstance(points, list) or len(points) < 2 or not all(isinstance(p, list) and len(p) == 2
                                                                          for p in points):
                raise StudyError(f"stress.profile = {brief(points)}: expected a list of at least two [y, N_x] pairs")
            if len(points) > MAX_LIST:
                raise StudyError(f"stress.profile: {len(points)} points; allowed: at most {MAX_LIST}")
            kwargs["profile"] = tuple((check_range(f"stress.profile[{k}][0]", to_si(y, "m", f"stress.profile[{k}][0]"),
                                                   0.0, blade.width, unit="m"), to_si(n, "N/m", f"stress.profile[{k}][1]"))
                                      for k, (y, n) in enumerate(points))  # y across the width
        stress = Stress(**kwargs)

    controllers = parse_controllers(data.get("controller"), len(sensors))
    written = data.get("controller")
    controller = copy.deepcopy(written if isinstance(written, dict) else written[0]) if controllers else None

    return Study(source=source, blade=blade, operation=operation, discretisation=discretisation, loads=loads,
                 actuators=tuple(actuators), sensors=tuple(sensors), disturbances=tuple(disturbances),
                 guides=guides, ends=ends, stress=stress, damping=_parse_damping(data.get("damping", {})),
                 controller=controller, controllers=controllers, analysis=Analysis(), data=data)


def _check_keys_sections(data):
    for key in data:
        if key in SECTIONS:
            continue
        what = "section" if isinstance(data[key], (dict, list)) else "top-level key"
        message = f"unknown {what} {key!r} (allowed sections: {', '.join(SECTIONS)})"
        owners = [s for s in SECTIONS if key in KEYS.get(s, ())]
        close = difflib.get_close_matches(str(key), SECTIONS, n=1)
        if owners:
            message += f"; {key!r} belongs in [{owners[0]}]"
        elif close:
            message += f"; did you mean {close[0]!r}?"
        raise StudyError(message)


def _parse_discretisation(table, plate):
    basis = _string(table, "discretisation", "basis", "polynomial")
    terms = table.get("terms", 12)
    if plate and isinstance(terms, list):
        if len(terms) != 2:
            raise StudyError(f"discretisation.terms = {brief(terms)}: plates take [terms_x, terms_y]")
        pair = tuple(integer(f"discretisation.terms[{i}]", t, 1, MAX_TERMS) for i, t in enumerate(terms))
        if pair[0] * pair[1] > MAX_PLATE_TERMS:
            raise StudyError(f"discretisation.terms = {list(pair)}: {pair[0] * pair[1]} terms in all; allowed: "
                             f"terms_x * terms_y <= {MAX_PLATE_TERMS}")
        return Discretisation(basis=basis, terms=pair)
    if isinstance(terms, list):
        raise StudyError(f"discretisation.terms = {brief(terms)}: expected an integer >= 1"
                         f" ([terms_x, terms_y] is for plates)")
    if isinstance(terms, int) and not isinstance(terms, bool) and terms > MAX_TERMS:
        raise StudyError(f"discretisation.terms = {brief(terms)}: allowed range is [1, {MAX_TERMS}]")
    return Discretisation(basis=basis, terms=terms)


def _parse_load(name, table, blade, ends=("pinned", "pinned")):
    plate = blade.model == "plate"
    kind = _string(table, name, "kind")
    if kind not in LOAD_KINDS:
        raise StudyError(f"{name}.kind = {kind!r}: allowed values are {', '.join(map(repr, LOAD_KINDS))}")
    at = _position(table, name, blade, required=False)
    region = _pair(table, name, "region", "m") if "region" in table else None
    edge = _string(table, name, "edge", None)
    if edge is not None:
        if not plate:
            raise StudyError(f"{name}.edge = {edge!r}: only plates have edges (blade.model = {blade.model!r});"
                             f" use 'at' or 'region'")
        if edge not in PLATE_EDGES:
            raise StudyError(f"{name}.edge = {edge!r}: allowed values are {', '.join(map(repr, PLATE_EDGES))}")
        if at is not None:
            raise StudyError(f"{name}: give either 'at' (a point load) or 'edge', not both")
    geometry = "point" if at is not None else ("length" if edge is not None or not plate else "area")
    if "value" not in table:
        raise StudyError(f"{name}.value: missing (required, in {unit_label(load_unit(kind, geometry, name))})")
    value = to_si(table["value"], load_unit(kind, geometry, name), f"{name}.value")
    kwargs = {"kind": kind, "value": value, "at": at, "region": region, "name": name}
    if "components" in table:
        kwargs["components"] = _string(table, name, "components")
        if kind != "follower":   # the default, "both", given to a spring would be ignored
            raise StudyError(f"{name}.components = {kwargs['components']!r}: only follower loads have components")
    if edge is not None:
        kwargs["edge"] = edge
    load = _construct(Load, **kwargs)
    load.validate_on(blade.span, blade.width if plate else None, ends=ends)
    return load


def _parse_damping(table):
    table = _table(table, "damping", KEYS["damping"])
    kwargs = {}
    if "rayleigh" in table:
        value = table["rayleigh"]
        if not isinstance(value, list) or len(value) != 2:
            raise StudyError(f"damping.rayleigh = {brief(value)}: expected [alpha (1/s), beta (s)]")
        kwargs["rayleigh_mass"] = to_si(value[0], "1/s", "damping.rayleigh[0]")
        kwargs["rayleigh_stiffness"] = to_si(value[1], "s", "damping.rayleigh[1]")
    if "modal" in table:
        modal = table["modal"]
        if isinstance(modal, list) and not 1 <= len(modal) <= MAX_LIST:
            raise StudyError(f"damping.modal: {len(modal)} ratios; allowed: 1 to {MAX_LIST} (or one for every mode)")
        kwargs["modal"] = tuple(modal) if isinstance(modal, list) else modal
    if "structural" in table:
        kwargs["structural"] = table["structural"]
    return Damping(**kwargs)


def _parse_analysis(table, core):
    table = _table(table, "analysis", KEYS["analysis"])
    kwargs = {}
    for key in ("modes", "mode_shapes", "error_estimate", "band_tolerance"):
        if key in table:
            kwargs[key] = table[key]

    sweeps = table.get("sweep", [])
    if not isinstance(sweeps, list):
        raise StudyError(f"analysis.sweep = {sweeps!r}: expected an array of tables [[analysis.sweep]]")
    kwargs["sweeps"] = tuple(_parse_sweep(f"analysis.sweep[{k}]", s, core) for k, s in enumerate(sweeps))

    if "converge" in table:
        key = "analysis.converge"
        sub = _table(table["converge"], key, KEYS[key])
        if "terms" not in sub:
            raise StudyError(f"{key}.terms: missing (required, [A, B])")
        terms = sub["terms"]
        if not isinstance(terms, list):
            raise StudyError(f"{key}.terms = {terms!r}: expected [A, B]")
        held = end_kinds(core.ends, core.blade.model, core.blade.span)[0] == ("pinned", "pinned")
        bases = sub.get("bases", list(BASES) if held else ["polynomial"])  # sines hold pinned ends only
        if not isinstance(bases, list):
            raise StudyError(f"{key}.bases = {bases!r}: expected a list such as ['polynomial', 'sine']")
        if not held and "sine" in bases:
            raise StudyError(f"{key}.bases = {bases!r}: sines hold pinned ends only, and this study's [[end]] "
                             "tables clamp or free an end; use ['polynomial']")
        kwargs["converge"] = ConvergeSpec(terms=tuple(terms), bases=tuple(bases), modes=sub.get("modes"))

    if "frequency_response" in table:
        key = "analysis.frequency_response"
        sub = _table(table["frequency_response"], key, KEYS[key])
        spec = FrequencyResponseSpec(
            input=sub.get("input", 0), output=sub.get("output", 0), points=sub.get("points", 400),
            lowest_hz=_number(sub, key, "lowest_hz", "Hz"), highest_hz=_number(sub, key, "highest_hz", "Hz"),
            measured=_measured_path(sub, key, core.source), fit_modes=sub.get("fit_modes", 0))
        for index, group, items in (("input", "actuator", core.actuators), ("output", "sensor", core.sensors)):
            count = len(items)
            if count == 0:
                raise StudyError(f"{key} needs at least one [[{group}]]")
            value = getattr(spec, index)
            if value >= count:
                raise StudyError(f"{key}.{index} = {value}: allowed range is [0, {count - 1}]"
                                 f" (the {group}s counting from 0)")
        kwargs["frequency_response"] = spec
    return Analysis(**kwargs)


def _measured_path(table, key, source):
    """``measured`` as a path (relative to the study file), checked to exist."""
    if "measured" not in table:
        return None
    value = _string(table, key, "measured")
    path = Path(value) if Path(value).is_absolute() else Path(source).parent / value
    if not path.is_file():
        raise StudyError(f"{key}.measured = {value!r}: no such file ({path})")
    try:
        _measured(str(path), *_stamp(path))
    except StudyError as error:
        raise StudyError(f"{key}.measured = {value!r}: {error}") from None
    return str(path)


def _stamp(path):
    stat = path.stat()
    return stat.st_mtime_ns, stat.st_size


@functools.lru_cache(maxsize=16)
def _measured(path, mtime, size):
    """The measured response, read once per version of the file (a study is parsed again by replace())."""
    from ..validation import read_frequency_response

    return read_frequency_response(path)


def _parse_sweep(name, table, core):
    if not isinstance(table, dict):
        raise StudyError(f"{name} = {table!r}: expected a table")
    _check_keys(table, name, KEYS["analysis.sweep"])
    over, unit = _parameter(core, f"{name}.over", _string(table, name, "over"), "modes")
    ends = {}
    for key in ("start", "stop"):
        if over == "tension" and key in table:
            ends[key] = tension_si(table[key], f"{name}.{key}", core.blade)
        else:
            ends[key] = _number(table, name, key, unit)
        try:  # the value must be one the study file accepts
            _parse_core(core._edited(over, ends[key], drop_analysis=True), core.source)
        except StudyError as error:
            raise StudyError(f"{name}.{key}: {error}") from None
    if "count" not in table:
        raise StudyError(f"{name}.count: missing (required, an integer >= 2)")
    if ends["start"] == ends["stop"]:
        raise StudyError(f"{name}: start and stop are both {ends['start']:g}")
    spec = SweepSpec(over=over, start=ends["start"], stop=ends["stop"], count=table["count"], modes=table.get("modes"),
                     name=name)
    core.check_values(over, spec.values, f"{name} = {spec.start:g}:{spec.stop:g}:{spec.count}")  # as --over's
    return spec


def _parameter(core, name, key, use="loop", others=()):
    """A study parameter by its short name, and its unit (``speed``, ``load.0.value``...); one that cannot act
    on what ``use`` computes (:func:`~sawblade.study.parameters.check_acting`) is refused."""
    if not isinstance(key, str):
        raise StudyError(f"{name} = {key!r}: a parameter is named by a string such as 'speed'")
    try:
        unit = core.parameter_units(key)
    except StudyError:
        raise StudyError(f"{name} = {key!r}: not a numeric parameter"
                         f" (allowed: {', '.join(core.numeric_parameters())})") from None
    key = core._resolve(key)
    check_acting(core, key, use, others, where=name)
    # the short names the model's parameters use
    return (key.split(".", 1)[1] if key.startswith("operation.") else key), unit


def _axis_values(core, name, key, spec, unit):
    """Values of one grid axis in SI, each checked as the study file would be."""
    from ..grid import parse_axis

    if isinstance(spec, list):
        if len(spec) > MAX_COUNT:
            raise StudyError(f"{name}: {len(spec)} values; allowed: at most {MAX_COUNT}")
        spec = [_axis_value(core, key, v, unit, f"{name}[{k}]") for k, v in enumerate(spec)]
    elif not isinstance(spec, str):
        spec = _axis_value(core, key, spec, unit, name)
    values = parse_axis(name, spec)
    core.check_values(key, values, name)
    return values


def _axis_value(core, key, value, unit, name):
    return tension_si(value, name, core.blade) if key == "tension" else to_si(value, unit, name)


def _sub_tables(table, section, key):
    """``(label, table)`` of each ``[[section.key]]``, keys checked."""
    items = table.get(key, [])
    if not isinstance(items, list):
        raise StudyError(f"{section}.{key} = {items!r}: expected an array of tables [[{section}.{key}]]")
    return [(f"{section}.{key}[{k}]", _table(item, f"{section}.{key}[{k}]", KEYS[f"{section}.{key}"]))
            for k, item in enumerate(items)]


def _parse_robustness(table, core):
    key = "robustness"
    table = _table(table, key, KEYS[key])
    if not core.controllers:
        raise StudyError("[robustness] needs at least one [controller] or [[controller]] table")
    if not core.actuators or not core.sensors:
        raise StudyError("[robustness] needs at least one [[actuator]] and one [[sensor]]")
    known = [c["name"] for c in core.controllers]
    names = table.get("controllers")
    if names is not None:
        names = controller_names(names, known, "robustness.controllers")
    flags = {flag: _flag(table, key, flag, default)
             for flag, default in (("margin", True), ("nugap", True), ("peak_gain", False), ("certify", False))}
    grids = []
    for name, item in _sub_tables(table, "robustness", "grid"):
        over = item.get("over")
        if not isinstance(over, dict) or not over:
            raise StudyError(f"{name}.over = {over!r}: expected a table such as {{ speed = \"0:60:61\", "
                             "eta = [1.0, 0.0] }")
        axes = {}
        for param, spec in over.items():
            short, unit = _parameter(core, f"{name}.over", param, others=tuple(over))
            if short in axes:
                raise StudyError(f"{name}.over: {param!r} is given twice")
            axes[short] = _axis_values(core, f"{name}.over.{param}", short, spec, unit)
        points = math.prod(v.size for v in axes.values())
        if points > MAX_GRID_POINTS:
            raise StudyError(f"{name}.over: {points} grid points; allowed: at most {MAX_GRID_POINTS}")
        title = _string(item, name, "title", "Robustness over " + " x ".join(axes))
        grids.append(GridSpec(title, tuple(axes), tuple(axes.values())))
    synthesis = []
    for name, item in _sub_tables(table, "robustness", "synthesis"):
        controller = _string(item, name, "controller", known[0])
        if controller not in known:
            raise StudyError(f"{name}.controller = {controller!r}: not a [[controller]] name (names: "
                             f"{', '.join(known)})")
        if "over" not in item or "values" not in item:
            raise StudyError(f"{name}: needs over (a parameter) and values (a list or 'START:STOP:COUNT')")
        over, unit = _parameter(core, f"{name}.over", item["over"])
        values = _axis_values(core, f"{name}.values", over, item["values"], unit)
        title = _string(item, name, "title", f"Synthesis x analysis over {over} ({controller})")
        synthesis.append(SynthesisSpec(title, controller, over, tuple(float(v) for v in values), name=name))
    limits = []
    for name, item in _sub_tables(table, "robustness", "limit"):
        if "over" not in item or "upper" not in item:
            raise StudyError(f"{name}: needs over (an affine parameter such as 'load.0.value') and upper")
        over, unit = _parameter(core, f"{name}.over", item["over"])
        check_limit_over(name, over, item["over"])
        lower = _number(item, name, "lower", unit, 0.0)
        upper = _number(item, name, "upper", unit)
        lower, upper = check_limit_range(name, lower, upper)
        for end, value in (("lower", lower), ("upper", upper)):
            try:
                _parse_core(core._edited(over, value, drop_analysis=True), core.source)
            except StudyError as error:
                raise StudyError(f"{name}.{end}: {error}") from None
        tolerance, samples, locus, margin = check_limit_search(
            name, _number(item, name, "tolerance", "1", 1e-4), item.get("samples", 21), item.get("locus", 41),
            _number(item, name, "margin", "1/s", 0.0))
        title = _string(item, name, "title", f"Largest stable {over}")
        limits.append(LimitSpec(title, over, lower, upper, tolerance, samples, locus, margin,
                                _flag(item, name, "convergence", True), name=name))
    return Robustness(controllers=names, grids=tuple(grids), synthesis=tuple(synthesis), limits=tuple(limits),
                      **flags)
