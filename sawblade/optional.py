"""Optional dependencies loaded only where they are used.

Some libraries look for dask.distributed or dask just in case (pint, to wrap
dask arrays; xarray's NetCDF writer, to ask whether a cluster runs the
computation): importing them costs 0.2-0.5 s in a process that never uses
them; xarray imports ``dask.array`` (0.4-0.6 s) at the first array it
wraps, to know whether it is a dask array. :func:`hidden` makes such a module
look absent for the moment of the look, :func:`hide` for the rest of a
process (the ``sawblade`` command without ``--scheduler``, a campaign's
worker processes), and only while nothing in the process has imported it: a
process that uses dask (a grid sent to a scheduler) imports it first and
keeps it. A library that looked while dask was hidden may remember it as
absent (xarray does): Python code that calls :func:`sawblade.cli.main` and
then wraps dask arrays in xarray should import xarray first.
"""

from __future__ import annotations

import contextlib
import sys

__all__ = ["hide", "reveal", "hidden", "write_netcdf", "REMEMBERING"]

#: ``{module: libraries that remember whether it is installed once they have looked}`` (xarray's
#: ``module_available`` is cached: hidden after xarray looked, dask would be imported half way)
REMEMBERING = {"dask": ("xarray",)}


def hide(name):
    """From now on, ``import name`` fails in this process as if ``name`` were not installed (a ``None`` entry
    in ``sys.modules``), unless it or one of its submodules is imported already, or a library of
    :data:`REMEMBERING` for ``name`` is (it may have seen ``name`` installed, and would import it later).

    Returns
    -------
    bool
        True where it was hidden (:func:`reveal` undoes it).
    """
    remembering = REMEMBERING.get(name, ())
    if any(key == name or key.startswith(name + ".") or key in remembering for key in sys.modules):
        return False
    sys.modules[name] = None
    return True


def reveal(name):
    """Undo :func:`hide`: a later ``import name`` loads the module as usual."""
    if name in sys.modules and sys.modules[name] is None:
        del sys.modules[name]


@contextlib.contextmanager
def hidden(name):
    """:func:`hide` ``name`` within the block only."""
    hid = hide(name)
    try:
        yield
    finally:
        if hid:
            reveal(name)


def write_netcdf(ds, path):
    """Write an xarray Dataset as NetCDF-4 (h5netcdf) at ``path`` (a path or a string).

    The file is replaced whole or not at all (:func:`sawblade.files.replacing`).
    xarray's writer imports dask.distributed (0.45 s) to see whether a
    cluster is computing; none is where distributed is not imported yet.
    """
    from .files import replacing

    with hidden("distributed"), replacing(path) as temporary:
        ds.to_netcdf(temporary, engine="h5netcdf")
