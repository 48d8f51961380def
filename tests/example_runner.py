"""Import and run the scripts in ``examples/`` (shared by the example tests)."""

import importlib.util
import sys
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"

_RESULTS = {}


def load_example(name):
    """Import ``examples/<name>.py`` as a module."""
    path = EXAMPLES / f"{name}.py"
    spec = importlib.util.spec_from_file_location(f"sawblade_example_{name}", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def run(name, **kwargs):
    """``main(**kwargs)`` of an example, computed once per test session."""
    key = (name, tuple(sorted(kwargs.items())))
    if key not in _RESULTS:
        _RESULTS[key] = load_example(name).main(**kwargs)
    return _RESULTS[key]
