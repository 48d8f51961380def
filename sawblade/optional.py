"""Optional dependencies loaded only where they are used.

Some libraries look for dask.distributed or dask just in case (pint, to wrap
dask arrays; xarray's NetCDF writer, to ask whether a cluster runs the
computation): importing them costs 0.2-0.5 s in a process that never uses
them. :func:`hidden` makes such a module look absent for the moment of the
look, and only while nothing in the process has imported it: a process that
uses dask (a grid sent to a scheduler) imports it first and keeps it.
"""

from __future__ import annotations

import contextlib
import sys

__all__ = ["hidden", "write_netcdf"]


@contextlib.contextmanager
def hidden(name):
    """Within the block, ``import name`` fails as if ``name`` were not installed, unless it is imported already.

    A ``None`` entry in ``sys.modules`` makes the import raise ImportError;
    the entry is removed afterwards, so a later import loads the module as usual.
    """
    if name in sys.modules or any(key.startswith(name + ".") for key in sys.modules):
        yield
        return
    sys.modules[name] = None
    try:
        yield
    finally:
        if name in sys.modules and sys.modules[name] is None:
            del sys.modules[name]


def write_netcdf(ds, path):
    """Write an xarray Dataset as NetCDF-4 (h5netcdf) at ``path`` (a path or a string).

    xarray's writer imports dask.distributed (0.45 s) to see whether a
    cluster is computing; none is where distributed is not imported yet.
    """
    with hidden("distributed"):
        ds.to_netcdf(path, engine="h5netcdf")
