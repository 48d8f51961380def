"""Generic state-space numerics, used by every layer above: no blade physics here.

* :mod:`.statespace` -- ``(A, B, C, D)`` of a system, systems from matrices;
* :mod:`.stability` -- the one rule for "is it stable" (the imaginary-axis band);
* :mod:`.scaling` -- balancing and real modal forms, each named by its method;
* :mod:`.frequency` -- frequency responses, grids through the poles, peak search;
* :mod:`.norms` -- the H-infinity norm (certified) and the H2 norm;
* :mod:`.loops` -- the one closed-loop builder (lower LFT), closed-loop poles;
* :mod:`.riccati` -- refined and checked Riccati solutions;
* :mod:`.noise` -- white noise through a system, sampled exactly, drawn from the input's projections.
"""

from .frequency import ModalResponse, SchurResponse, frequency_model, maximise, sweep_grid
from .loops import closed_loop_poles, lft_matrices, loop_matrices, lower_lft
from .norms import h2_norm, hinf_norm
from .scaling import balance, modal_balanced, modal_scaled, real_modal_transform
from .stability import axis_band, is_stable, stability_slack
from .statespace import as_statespace, matrices, statespace

__all__ = ["ModalResponse", "SchurResponse", "frequency_model", "maximise", "sweep_grid",
           "closed_loop_poles", "lft_matrices", "loop_matrices", "lower_lft",
           "h2_norm", "hinf_norm",
           "balance", "modal_balanced", "modal_scaled", "real_modal_transform",
           "axis_band", "is_stable", "stability_slack",
           "as_statespace", "matrices", "statespace"]
