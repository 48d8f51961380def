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

__all__ = ["loopshape", "LoopShapingResult"]
