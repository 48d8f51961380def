"""sawblade: vibration and active control of bandsaw blades and axially moving materials."""

from .blade import Actuator, Blade, Damping, Discretisation, Disturbance, Guide, Load, Material, Operation, Sensor, Stress
from .errors import NumericalError, SawbladeWarning, StudyError
from .model import ParametricSystem, SecondOrderSystem, build_model
from .plate import PlateSystem
from .modes import Modes, critical_speed, eigenmodes, instability_onset
from .study import Study, load_study, parse_study

__version__ = "0.1.0"

__all__ = [
    "Actuator", "Blade", "Damping", "Discretisation", "Disturbance", "Guide", "Load", "Material", "Operation", "Sensor",
    "Stress", "PlateSystem",
    "NumericalError", "SawbladeWarning", "StudyError",
    "ParametricSystem", "SecondOrderSystem", "build_model",
    "Modes", "critical_speed", "eigenmodes", "instability_onset",
    "Study", "load_study", "parse_study",
]

from .control import loopshape  # noqa: E402

__all__ += ["loopshape"]

from .robust import gap, nugap, stability_margin  # noqa: E402

__all__ += ["gap", "nugap", "stability_margin"]
