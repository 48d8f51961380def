"""sawblade: vibration and active control of bandsaw blades and axially moving materials.

The package follows the data flow (``docs/architecture.md``): a study file
(:mod:`sawblade.study`) describes a blade and its loads (:mod:`sawblade.blade`),
which become operator matrices (:mod:`sawblade.operators`, :mod:`sawblade.stress`)
and a parametric second-order system (:mod:`sawblade.model`, :mod:`sawblade.plate`);
that gives modes and sweeps (:mod:`sawblade.modes`, :mod:`sawblade.sweep`) or a
plant (:mod:`sawblade.plant`) for controllers (:mod:`sawblade.control`), whose loops
are judged (:mod:`sawblade.closedloop`, :mod:`sawblade.robust`) in studies that end
in a report (:mod:`sawblade.studies`).
"""

import sys
import types

from .version import __version__

__all__ = [
    "__version__",
    "Actuator", "Blade", "Damping", "Discretisation", "Disturbance", "End", "Guide", "Load", "Material", "Operation",
    "Sensor", "Stress",
    "NumericalError", "SawbladeWarning", "StudyError",
    "ParametricSystem", "SecondOrderSystem", "build_model", "PlateSystem",
    "Modes", "critical_speed", "eigenmodes", "instability_onset", "sweep",
    "Study", "load_study", "parse_study",
    "plant", "generalized_plant",
    "hinf_norm", "h2_norm", "lower_lft", "closed_loop_poles",
    "rate_feedback", "lqg", "h2", "hinf", "loopshape", "reduce_controller", "discretise", "export_json", "load_json",
    "nugap", "gap", "directed_gap", "stability_margin", "robustly_stable", "loop_margins",
    "design", "analyse", "robustness_grid", "run_study",
    "certify_stability", "StabilityCertificate",
    "simulate_ramp", "SpeedRamp",
    "ScheduledController", "certify_schedule",
    "limit_blas_threads",
]

# Entry points are imported on first use (PEP 562), so that ``import sawblade`` and the
# command line start without loading python-control, matplotlib or xarray.
_ENTRY_POINTS = {
    "certify_stability": (".closedloop.certify", "certify_stability"),
    "StabilityCertificate": (".closedloop.guardian", "StabilityCertificate"),
    "simulate_ramp": (".closedloop.ramp", "simulate_ramp"),
    "SpeedRamp": (".closedloop.ramp", "SpeedRamp"),
    "certify_schedule": (".closedloop.scheduled", "certify_schedule"),
    "ScheduledController": (".control.schedule", "ScheduledController"),
    "limit_blas_threads": (".bounds", "limit_blas_threads"),
    "Actuator": (".blade", "Actuator"),
    "Blade": (".blade", "Blade"),
    "Damping": (".blade", "Damping"),
    "Discretisation": (".blade", "Discretisation"),
    "Disturbance": (".blade", "Disturbance"),
    "End": (".blade", "End"),
    "Guide": (".blade", "Guide"),
    "Load": (".blade", "Load"),
    "Material": (".blade", "Material"),
    "Operation": (".blade", "Operation"),
    "Sensor": (".blade", "Sensor"),
    "Stress": (".blade", "Stress"),
    "discretise": (".control", "discretise"),
    "export_json": (".control", "export_json"),
    "h2": (".control", "h2"),
    "hinf": (".control", "hinf"),
    "load_json": (".control", "load_json"),
    "loopshape": (".control", "loopshape"),
    "lqg": (".control", "lqg"),
    "rate_feedback": (".control", "rate_feedback"),
    "reduce_controller": (".control", "reduce_controller"),
    "NumericalError": (".errors", "NumericalError"),
    "SawbladeWarning": (".errors", "SawbladeWarning"),
    "StudyError": (".errors", "StudyError"),
    "closed_loop_poles": (".lti", "closed_loop_poles"),
    "h2_norm": (".lti", "h2_norm"),
    "hinf_norm": (".lti", "hinf_norm"),
    "lower_lft": (".lti", "lower_lft"),
    "ParametricSystem": (".model", "ParametricSystem"),
    "SecondOrderSystem": (".model", "SecondOrderSystem"),
    "build_model": (".model", "build_model"),
    "Modes": (".modes", "Modes"),
    "critical_speed": (".modes", "critical_speed"),
    "eigenmodes": (".modes", "eigenmodes"),
    "instability_onset": (".modes", "instability_onset"),
    "generalized_plant": (".plant", "generalized_plant"),
    "plant": (".plant", "plant"),
    "PlateSystem": (".plate", "PlateSystem"),
    "directed_gap": (".robust", "directed_gap"),
    "gap": (".robust", "gap"),
    "loop_margins": (".robust", "loop_margins"),
    "nugap": (".robust", "nugap"),
    "robustly_stable": (".robust", "robustly_stable"),
    "stability_margin": (".robust", "stability_margin"),
    "Study": (".study", "Study"),
    "load_study": (".study", "load_study"),
    "parse_study": (".study", "parse_study"),
    "analyse": (".studies", "analyse"),
    "design": (".studies", "design"),
    "robustness_grid": (".studies", "robustness_grid"),
    "run_study": (".studies", "run_study"),
    "sweep": (".sweep", "sweep_model")
}


class _Package(types.ModuleType):
    """The package, whose entry points ``plant`` and ``sweep`` share their names with submodules: the import
    system binds a submodule as an attribute of its package when it is first imported (by sawblade itself, or
    ``from sawblade.plant import ...``), which made ``sb.plant`` the module ("'module' object is not callable").
    That binding is declined for those names; the submodules stay in ``sys.modules`` (``importlib.import_module``,
    ``from sawblade.plant import plant_matrices``)."""

    def __setattr__(self, name, value):
        if name in _ENTRY_POINTS and isinstance(value, types.ModuleType):
            return
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package


def __getattr__(name):
    if name in _ENTRY_POINTS:
        import importlib

        module, attribute = _ENTRY_POINTS[name]
        value = getattr(importlib.import_module(module, __name__), attribute)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'sawblade' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
