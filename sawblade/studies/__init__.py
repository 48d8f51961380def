"""Studies: what a study file asks for, end to end, and the report it writes.

* :mod:`.designs` -- the ``[controller]`` of a study designed and analysed;
* :mod:`.grids` -- robustness grids and synthesis x analysis over many operating points;
* :mod:`.run` -- :func:`run_study`, a list of report sections;
* :mod:`.campaign` -- :func:`run_campaign`, several studies into one report, in worker processes;
* :mod:`.sections`, :mod:`.control` -- one function per report section;
* :mod:`.output` -- how a section saves a figure and shows it; the output folder's lock.

Names are loaded on first use (PEP 562), so that importing one light module of
the package (:mod:`.campaign`, :mod:`.output`) does not import the analyses.
"""

import importlib

#: each public name and the module that defines it
_WHERE = {"Design": "designs", "analyse": "designs", "design": "designs", "design_all": "grids",
          "robustness_grid": "grids", "synthesis_analysis": "grids", "modes_summary": "run", "parse_range": "run",
          "run_study": "run", "sweep_study": "run", "run_campaign": "campaign"}

__all__ = list(_WHERE)


def __getattr__(name):
    if name not in _WHERE:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{_WHERE[name]}", __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_WHERE))
