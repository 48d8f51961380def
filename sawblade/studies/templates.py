"""Commented starting studies for ``sawblade init narrow|wide|multispan``.

Each is a valid study file (``sawblade modes`` and ``sawblade run`` accept it as
written) whose comments say what every key means, its unit and its range, so that
a practitioner edits numbers rather than looks up names.
"""

from __future__ import annotations

from ..errors import StudyError

__all__ = ["TEMPLATES", "template"]

_NARROW = '''\
# A narrow bandsaw blade (a translating, tensioned beam) with one force actuator,
# one position sensor, a disturbance and a loop-shaping controller.
# Made by `sawblade init narrow`; edit the numbers, then
#   sawblade modes FILE          eigenvalues at the operating point
#   sawblade run FILE --out DIR  everything below, with an HTML report
# Plain numbers are SI; any dimensional value may be a string with a unit
# ("0.9 mm", "40 kN", "3000 ft/min"). An unknown key is an error.

[blade]
model = "beam"            # "string" | "beam" | "plate" (see `sawblade init wide`)
span = "0.9 m"            # between the supports (guides or wheels), > 0
width = "30 mm"           # > 0
thickness = "0.9 mm"      # > 0

[material]                # steel; omit the table for these defaults
youngs_modulus = "200 GPa"
density = "7850 kg/m^3"
poisson_ratio = 0.3       # in (-1, 0.5)

[operation]
tension = "300 N"         # static strain force R0; or a stress ("11 MPa") times width x thickness
speed = "40 m/s"          # band speed, >= 0
eta = 1.0                 # tension rise with speed, [0, 1]: 1 hanging counterweight, 0 fixed wheels
xi = 0.0                  # upstream tension fall per unit in-line (cutting) load, [0, 1]

[discretisation]
basis = "polynomial"      # "polynomial" (spectral elements, converges fast) | "sine"
terms = 30                # degrees of freedom of the span, [1, 400]

[[load]]                  # air and guide damping, distributed over the whole span
kind = "damper"           # "spring" | "damper" | "follower" | "mass"
value = 0.5               # per metre when distributed (N s/m^2); at a point: N/m, N s/m, N, kg
# at = 0.45               # a point load at x (m, inside the span); or
# region = [0.2, 0.7]     # a load over x1 < x2; neither: the whole span

[[actuator]]              # a point force input at x = 0.25 m (on no node of the low modes: 0.3 m = l/3 is mode 3's)
at = 0.25
model = "force"           # "force" | "second_order" | "electromagnet"

[[sensor]]                # a position sensor, collocated
at = 0.25
measures = "position"     # "position" | "velocity"
gain = 2000.0             # V/m: an eddy-current probe (2 V/mm); the weights below are sized for this scale

[[disturbance]]           # a point force at mid-span (cutting and wheel excitation)
at = 0.45
kind = "impulse"          # "impulse" | "sinusoid" | "random"

[controller]              # u = -K y; `sawblade design FILE --out K.json` writes K
kind = "hinf_loopshaping" # "rate" | "lqg" | "h2" | "hinf" | "hinf_loopshaping"
W1 = { num = [0.03, 3.0], den = [1.0, 1.0] }   # pre-compensator (descending powers of s)
factor = 1.1              # gamma = factor * gamma_min, > 1
modes = 4                 # design on the 4 lowest stationary modes (checked on the full plant)

[analysis]                # what `sawblade run` computes
modes = 6
error_estimate = true
mode_shapes = 4

[[analysis.sweep]]        # a Campbell diagram over speed
over = "speed"            # speed | tension | eta | xi | load.0.value | any numeric dotted key
start = 0.0
stop = 60.0
count = 31                # [2, 20001]
'''

_WIDE = '''\
# A wide bandmill blade (a translating Kirchhoff plate) between two guides,
# strained to 100 MPa and roll tensioned, on a hanging counterweight.
# Made by `sawblade init wide`; edit the numbers, then `sawblade modes FILE`
# or `sawblade run FILE --out DIR`.
# Plain numbers are SI; any dimensional value may be a string with a unit.
# Across the width, y = 0 is the cutting (tooth) edge and y = width the back edge;
# x runs along the band from the upstream support (x = 0) to x = span.

[blade]
model = "plate"
span = "0.8 m"            # between the guides
width = "250 mm"
thickness = "1.5 mm"

[operation]
tension = "100 MPa"       # a stress is converted with the cross-section: 100 MPa x 250 mm x 1.5 mm = 37.5 kN
speed = "45 m/s"
eta = 1.0                 # 1 counterweight, 0 fixed wheels

[stress]                  # in-plane stress beyond the uniform strain [N/m]
tensioning = "20 kN/m"    # roll tensioning: edge value of the self-equilibrated parabola
# tilt = 0.0              # wheel tilt: +tilt at the cutting edge, -tilt at the back
# crown = 0.0             # wheel crown: +crown at the middle

[discretisation]
basis = "polynomial"
terms = [12, 6]           # [along the band, across the width]; terms_x * terms_y <= 2500

[[load]]                  # the timber restrains the cutting edge over part of the span
kind = "spring"
value = "10 kN/m^2"       # per metre of edge (an edge load); per m^2 over an area; N/m at a point
edge = "cutting"          # "cutting" (y = 0) | "back" (y = width)
region = [0.2, 0.6]       # x1 < x2 along the span (m)

[analysis]
modes = 6
error_estimate = false
mode_shapes = 4

[[analysis.sweep]]
over = "speed"
start = 0.0
stop = 60.0
count = 13
'''

_MULTISPAN = '''\
# A wide blade from wheel to wheel held by two guides: an upstream non-cutting
# span, the cutting span between the guides and a downstream non-cutting span.
# The cutting force acts along the cutting edge on part of the cutting span.
# Made by `sawblade init multispan`; edit the numbers, then `sawblade modes FILE`
# or `sawblade run FILE --out DIR`.
# Across the width, y = 0 is the cutting (tooth) edge and y = width the back edge.

[blade]
model = "plate"
span = "2.0 m"            # wheel to wheel
width = "250 mm"
thickness = "1.5 mm"

[operation]
tension = "100 MPa"       # a stress, times width x thickness: 37.5 kN
speed = "45 m/s"
eta = 1.0

[stress]
tensioning = "20 kN/m"

[discretisation]
basis = "polynomial"
terms = [24, 6]           # the whole band; more along x than a single span needs

[[guide]]                 # guides at x (0 < at < span), holding the whole width
at = 0.6
model = "constraint"      # "constraint" (exact) | "springs" (stiffness N/m^3 over pad x length)

[[guide]]
at = 1.4
model = "constraint"

[[load]]                  # cutting force per metre of cut, on the cutting span only
kind = "follower"
value = "2 kN/m"
edge = "cutting"
region = [0.7, 1.3]       # inside the cutting span [0.6, 1.4]

[analysis]
modes = 6
error_estimate = false
mode_shapes = 4
'''

#: the starting studies by name
TEMPLATES = {"narrow": _NARROW, "wide": _WIDE, "multispan": _MULTISPAN}


def template(name):
    """The text of a starting study (``"narrow"``, ``"wide"`` or ``"multispan"``)."""
    try:
        return TEMPLATES[name]
    except KeyError:
        raise StudyError(f"init {name!r}: no such template (allowed: {', '.join(TEMPLATES)})") from None
