"""Controller synthesis for the blade plants.

Every controller here is returned for negative feedback, ``u = -K y``
(from the sensor outputs to the actuator commands), which is also the
convention of ``K.json`` and of :func:`sawblade.stability_margin` with its
default ``sign=-1``.

This subpackage is called ``sawblade.control``; inside it, ``import control``
(an absolute import) still means the python-control package.
"""

from __future__ import annotations

from .loopshape import LoopShapingResult, loopshape
from .reduce import ControllerReduction, PlantReduction, reduce_controller, reduce_plant
from .discrete import discretise, export_c_header, export_json, load_json, simulate_sampled

__all__ = ["loopshape", "LoopShapingResult"]
__all__ += ["reduce_plant", "reduce_controller", "PlantReduction", "ControllerReduction"]
__all__ += ["discretise", "export_json", "load_json", "export_c_header", "simulate_sampled"]
from .synthesis import (Design, HinfResult, analyse, closed_loop_poles, design, h2, h2_norm, hinf, lower_lft, lqg,
                        lqg_generalized_plant, rate_feedback)

__all__ += ["design", "analyse", "Design", "rate_feedback", "lqg", "lqg_generalized_plant", "h2", "hinf", "HinfResult",
            "lower_lft", "closed_loop_poles", "h2_norm"]
