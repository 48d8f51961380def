"""The package's layout rules, read from the source (imports inside functions included).

1. Every module belongs to a layer (``docs/architecture.md``) and imports only from
   its own layer or the layers below it.
2. No import cycle between modules.
3. No private name (``_x``) imported from another module.
4. No module over 900 lines.
5. ``sawblade/__init__.py`` has one literal ``__all__`` with the entry points users look for.
"""

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "sawblade"

#: lowest first; a module is named by its first component under sawblade/
LAYERS = [
    ("base", {"errors", "bounds", "units", "version", "optional", "files", "progress"}),
    ("lti", {"lti"}),
    ("physics", {"blade", "basis", "operators", "stress", "stress_convergence", "transducers", "end_springs"}),
    ("eigen-analysis", {"modes", "sweep"}),
    ("models", {"model", "plate"}),
    ("analysis", {"convergence", "validation", "grid"}),
    ("robustness measures", {"robust"}),
    ("plant", {"plant"}),
    ("control", {"control"}),
    ("closed loops", {"closedloop"}),
    ("study files", {"study"}),
    ("drawing", {"plots", "plots_stress", "plots_robust", "placement_plot", "report"}),
    ("studies", {"studies"}),
    ("command line", {"cli", "output_paths", "__init__"}),
]
MAX_LINES = 900


def _modules():
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = path
    return out


MODULES = _modules()


def _imports(name, path):
    """``(target module, imported name)`` of every ``from sawblade... import`` in a module."""
    tree = ast.parse(path.read_text())
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[:len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target == "sawblade" or target.startswith("sawblade."):
                for alias in node.names:
                    yield target, alias.name
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.startswith("sawblade"):
                    yield alias.name, None


def _edges():
    edges = {name: set() for name in MODULES}
    for name, path in MODULES.items():
        for target, imported in _imports(name, path):
            full = f"{target}.{imported}" if imported else target
            edges[name].add(full if full in MODULES else target)
    return edges


def _layer(name):
    top = name.split(".")[1] if "." in name else "__init__"
    for index, (_, members) in enumerate(LAYERS):
        if top in members:
            return index
    raise AssertionError(f"{name} belongs to no layer of tests/test_layout.py (add it there and to "
                         f"docs/architecture.md)")


def test_every_module_has_a_layer():
    for name in MODULES:
        _layer(name)


def test_imports_point_down():
    bad = []
    for name, targets in _edges().items():
        for target in targets:
            if target in MODULES and _layer(target) > _layer(name):
                bad.append(f"{name} ({LAYERS[_layer(name)][0]}) imports {target} ({LAYERS[_layer(target)][0]})")
    assert not bad, "\n".join(bad)


def test_no_import_cycle():
    edges = _edges()
    state, stack, cycles = {}, [], []

    def visit(node):
        state[node] = 1
        stack.append(node)
        for nxt in sorted(edges.get(node, ())):
            if nxt not in MODULES or nxt == node:
                continue
            if state.get(nxt) == 1:
                cycles.append(stack[stack.index(nxt):] + [nxt])
            elif nxt not in state:
                visit(nxt)
        stack.pop()
        state[node] = 2

    for module in MODULES:
        if module not in state:
            visit(module)
    assert not cycles, "\n".join(" -> ".join(c) for c in cycles)


def test_no_private_name_imported_from_another_module():
    bad = []
    for name, path in MODULES.items():
        for target, imported in _imports(name, path):
            if imported and imported.startswith("_") and not imported.startswith("__") and target != name:
                bad.append(f"{name} imports {imported} from {target}")
    assert not bad, "\n".join(bad)


@pytest.mark.parametrize("name", sorted(MODULES))
def test_module_size(name):
    lines = len(MODULES[name].read_text().splitlines())
    assert lines <= MAX_LINES, f"{name} has {lines} lines (at most {MAX_LINES}): split it by idea"


def test_public_api_is_one_literal_all():
    tree = ast.parse((PACKAGE / "__init__.py").read_text())
    def targets(node):
        return node.targets if isinstance(node, ast.Assign) else [node.target]

    assigned = [node for node in tree.body if isinstance(node, (ast.Assign, ast.AugAssign))
                and any(getattr(t, "id", None) == "__all__" for t in targets(node))]
    assert len(assigned) == 1 and isinstance(assigned[0], ast.Assign), "one __all__ = [...] and no += to it"
    names = ast.literal_eval(assigned[0].value)
    for entry in ("sweep", "plant", "design", "hinf_norm", "nugap", "stability_margin", "loopshape", "load_study",
                  "gap", "run_study", "__version__", "certify_stability", "simulate_ramp"):
        assert entry in names
    import sawblade

    assert sorted(names) == sorted(set(names))
    for entry in names:
        assert hasattr(sawblade, entry), entry


def test_architecture_document_names_every_layer():
    text = (PACKAGE.parent / "docs" / "architecture.md").read_text()
    for _, members in LAYERS:
        for member in members - {"__init__"}:
            assert f"`{member}" in text, f"docs/architecture.md does not mention {member}"


def test_command_line_starts_without_heavy_libraries():
    """``import sawblade.cli`` (what ``sawblade --help``/``--version`` need) loads none of the heavy libraries;
    ``import sawblade`` neither: entry points are loaded on first use."""
    import subprocess
    import sys

    heavy = ("matplotlib", "control", "slycot", "h5py", "dask", "pint", "xarray", "scipy")
    code = ("import sys, sawblade, sawblade.cli; "
            f"print(','.join(m for m in {heavy!r} if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "", f"importing the command line loads {out}"


def test_a_campaigns_main_process_imports_no_analysis():
    """The process that starts a campaign's workers and gathers their sections imports neither the analyses
    nor python-control, matplotlib or xarray: the workers import them themselves, and would otherwise wait
    (``spawn``) for the main process to finish the same imports first."""
    import subprocess
    import sys

    heavy = ("matplotlib", "control", "slycot", "xarray", "sawblade.studies.run", "sawblade.closedloop")
    code = ("import sys, sawblade.studies.campaign; "
            f"print(','.join(m for m in {heavy!r} if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "", f"importing the campaign runner loads {out}"


def test_bad_study_file_is_refused_before_heavy_libraries_load(tmp_path):
    """A study file's error is the first output of ``sawblade run``: it must not wait for scipy and the rest."""
    import subprocess
    import sys

    bad = tmp_path / "bad.toml"
    bad.write_text("[blade]\nmodel = 'beam'\nlength = -1.0\n")
    heavy = ("matplotlib", "control", "slycot", "h5py", "dask", "pint", "xarray", "scipy")
    code = ("import sys\nfrom sawblade.cli import main\n"
            f"try:\n    code = main(['run', {str(bad)!r}])\nexcept SystemExit as stop:\n    code = stop.code\n"
            f"print(code, ','.join(m for m in {heavy!r} if m in sys.modules))")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert "bad.toml" in run.stderr and "length" in run.stderr, run.stderr
    assert run.stdout.split() == ["2"], f"refusing a bad study file loads {run.stdout.split()[1:]}"


def test_a_bad_value_with_a_unit_is_refused_with_pint_alone(tmp_path):
    """A value with a unit needs pint to be judged, and nothing more: pint's own look for dask (``dask.base``,
    0.2 s) is kept out, and dask still imports afterwards where a grid needs it."""
    import subprocess
    import sys

    bad = tmp_path / "bad.toml"
    bad.write_text("[blade]\nmodel = 'beam'\nspan = '-0.8 m'\nwidth = '30 mm'\nthickness = '0.9 mm'\n")
    heavy = ("matplotlib", "control", "slycot", "h5py", "dask", "xarray")
    code = ("import sys\nfrom sawblade.cli import main\n"
            f"try:\n    code = main(['run', {str(bad)!r}])\nexcept SystemExit as stop:\n    code = stop.code\n"
            f"print(code, 'pint' in sys.modules, ','.join(m for m in {heavy!r} if m in sys.modules))\n"
            "import dask.base\nprint(dask.base.__name__)")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert "bad.toml" in run.stderr and "blade.span" in run.stderr and "(0, 100000]" in run.stderr, run.stderr
    assert run.stdout.split() == ["2", "True", "dask.base"], f"refusing it loads {run.stdout.split()[2:-1]}"


def test_netcdf_is_written_without_importing_dask_distributed(tmp_path):
    """xarray's writer looks for a dask.distributed cluster (0.45 s to import); ``write_netcdf`` keeps that
    look out while distributed is not imported, writes the same file, and distributed still imports after it
    (and, imported, is left in place for the next write)."""
    import subprocess
    import sys

    path, again = tmp_path / "a.nc", tmp_path / "b.nc"
    code = ("import sys\nimport numpy as np\nimport xarray as xr\nfrom sawblade.optional import write_netcdf\n"
            "ds = xr.Dataset({'h2': (('x',), np.arange(4.0))}, coords={'x': [0.0, 1.0, 2.0, 3.0]}, "
            "attrs={'study': 's.toml'})\n"
            f"write_netcdf(ds, {str(path)!r})\nprint('distributed' in sys.modules)\n"
            f"back = xr.load_dataset({str(path)!r}, engine='h5netcdf')\n"
            "print(back.identical(ds))\n"
            "import distributed\n"
            f"write_netcdf(ds, {str(again)!r})\nprint(sys.modules['distributed'] is distributed)\n"
            f"print(xr.load_dataset({str(again)!r}, engine='h5netcdf').identical(ds))")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert run.stdout.split() == ["False", "True", "True", "True"], run.stdout + run.stderr


def test_hidden_module_imports_as_usual_after_the_block(monkeypatch):
    import sys

    from sawblade import optional

    name = "sawblade_no_such_module_for_this_test"
    monkeypatch.setattr(optional, "REMEMBERING", {})
    with optional.hidden(name):
        assert sys.modules[name] is None
        with pytest.raises(ImportError):
            __import__(name)
    assert name not in sys.modules
    with optional.hidden("sys"):        # imported already: left alone
        assert sys.modules["sys"] is sys
    monkeypatch.setattr(optional, "REMEMBERING", {name: ("sys",)})
    with optional.hidden(name):         # a library that remembers what it found is loaded: left alone
        assert name not in sys.modules


def test_entry_points_named_like_submodules_stay_functions():
    """``sb.plant`` and ``sb.sweep`` are functions, also once their submodules are imported (by sawblade's own
    analyses, or ``from sawblade.plant import ...``): the import system bound the module over the name, and
    ``sb.plant(model)`` said "'module' object is not callable". A fresh process, so that the order is real."""
    import subprocess
    import sys

    code = ("import importlib, sawblade as sb\n"
            "from sawblade.plant import plant_matrices\nimport sawblade.sweep\nfrom sawblade.studies import design\n"
            "print(callable(sb.plant), callable(sb.sweep), sb.plant.__module__, sb.sweep.__name__,\n"
            "      importlib.import_module('sawblade.sweep').__name__, callable(plant_matrices))\n"
            "sb.plant(sb.load_study('examples/narrow_rig_control.toml').model())\n")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         cwd=Path(__file__).resolve().parent.parent)
    assert run.stdout.split() == ["True", "True", "sawblade.plant", "sweep_model", "sawblade.sweep", "True"]
