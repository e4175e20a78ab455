"""Architecture guards: the public API exists, the packages are ours, data flows one way, and inside
dynamics the layers import only downwards with the command line on top."""

from __future__ import annotations

import ast
import importlib
import importlib.metadata
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGES = ["fem", "surrogate", "dynamics"]


@pytest.mark.parametrize("pkg", PACKAGES)
def test_all_names_exist_and_package_is_ours(pkg):
    mod = importlib.import_module(pkg)
    missing = [name for name in getattr(mod, "__all__", []) if not hasattr(mod, name)]
    assert missing == [], f"{pkg}.__all__ names missing attributes: {missing}"
    # A same-named distribution installed beside ours (PyPI has 'fem', 'surrogate', 'dynamics') would shadow it.
    # (A set: an editable install run from the checkout can list the same distribution twice.)
    assert set(importlib.metadata.packages_distributions()[pkg]) == {"gyrobeam"}


@pytest.mark.parametrize(
    ("pkg", "forbidden"),
    [
        ("fem", {"surrogate", "dynamics", "sklearn"}),
        ("surrogate", {"fem", "dynamics", "skfem"}),
        ("dynamics", {"fem", "skfem", "sklearn"}),
    ],
)
def test_dependency_direction(pkg, forbidden):
    """fem imports neither of the others; dynamics pulls in neither scikit-fem nor scikit-learn."""
    code = (f"import sys, {pkg}; bad = sorted(set({sorted(forbidden)!r}) & set(sys.modules)); "
            "print(','.join(bad)); sys.exit(1 if bad else 0)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, f"importing {pkg} also imported {proc.stdout.strip()} {proc.stderr[-500:]}"


# ---------------------------------------------------------------------------------------------------
# Layers inside dynamics: core → time domain → averaging → batch → analysis → report and plots → cli
# ---------------------------------------------------------------------------------------------------

DYNAMICS = Path(__file__).resolve().parents[1] / "dynamics"
#: Rank of each part of dynamics; a module may import only parts of its own rank or lower.
LAYER_RANK = {"errors": 0, "numerics": 0, "jsonio": 0, "core": 1, "timedomain": 2, "averaging": 3,
              "batch": 3.5, "analysis": 4, "report": 5, "cli": 6, "__main__": 6}


def _dynamics_modules() -> list[tuple[str, Path]]:
    out = []
    for path in sorted(DYNAMICS.rglob("*.py")):
        parts = path.relative_to(DYNAMICS.parent).with_suffix("").parts
        out.append((".".join(parts[:-1] if parts[-1] == "__init__" else parts), path))
    return out


def _rank(module: str) -> float:
    """Layer rank of a dynamics module name ('dynamics.averaging.response' -> 3)."""
    part = module.split(".")[1]
    assert part in LAYER_RANK, f"{module} belongs to no layer; add its part to LAYER_RANK"
    return LAYER_RANK[part]


def _imports(module: str, path: Path) -> list[tuple[int, str]]:
    """Every dynamics module `module` imports, at any depth (functions, TYPE_CHECKING blocks): (line, name)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = module if path.name == "__init__.py" else module.rsplit(".", 1)[0]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names if a.name.split(".")[0] == "dynamics"]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - node.level + 1]
                name = ".".join(base + ([node.module] if node.module else []))
            else:
                name = node.module or ""
            if name.split(".")[0] == "dynamics":
                # `from dynamics.core import electrostatics` imports the module dynamics.core.electrostatics
                out += [(node.lineno, f"{name}.{a.name}" if name.count(".") == 1 and _is_module(f"{name}.{a.name}")
                         else name) for a in node.names]
    return out


def _is_module(name: str) -> bool:
    rel = Path(*name.split(".")[1:])
    return (DYNAMICS / rel).with_suffix(".py").is_file() or (DYNAMICS / rel / "__init__.py").is_file()


def test_dynamics_layers_import_only_downwards():
    """AST of every dynamics module (function-level and type-checking imports included): no import of a
    higher layer, and no library module imports the package facade ``dynamics`` (its lazy names are for
    users; inside the package each name comes from the module that defines it)."""
    bad = []
    for module, path in _dynamics_modules():
        if module == "dynamics":
            continue                      # the facade: lazy names of every layer, by design
        for line, name in _imports(module, path):
            if name == "dynamics":
                bad.append(f"{path.relative_to(DYNAMICS.parent)}:{line} imports the package facade")
            elif _rank(name) > _rank(module):
                bad.append(f"{path.relative_to(DYNAMICS.parent)}:{line} ({module}) imports {name}")
    assert bad == [], "\n".join(bad)


def test_only_the_cli_prints_exits_or_configures_logging_and_matplotlib():
    """Library code never prints, never sys.exit()s, never sets a logger's level or a matplotlib backend."""
    bad = []
    for module, path in _dynamics_modules():
        if module != "dynamics" and _rank(module) == LAYER_RANK["cli"]:
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if not isinstance(node, ast.Call):
                continue
            f = node.func
            name = f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) else ""
            owner = f.value.id if isinstance(f, ast.Attribute) and isinstance(f.value, ast.Name) else ""
            if (name == "print" and isinstance(f, ast.Name)) or (owner, name) in {("sys", "exit"), ("matplotlib", "use")} \
                    or name in ("setLevel", "basicConfig"):
                bad.append(f"{path.relative_to(DYNAMICS.parent)}:{node.lineno} calls {owner + '.' if owner else ''}{name}")
    assert bad == [], "\n".join(bad)


_IMPORT_EACH = r"""
import importlib, multiprocessing as mp, sys
# Loaded once, before the fork: the third-party libraries and the two packages below dynamics (neither can
# load dynamics.cli: the layering; and if one did, every module below would be reported).
import numpy, scipy.integrate, scipy.optimize, scipy.linalg, scipy.interpolate, scipy.ndimage, scipy.stats
import gyrobase.device, gyrobase.process, surrogate

def probe(name):
    try:
        importlib.import_module(name)
    except BaseException as err:
        return [f"import failed: {type(err).__name__}: {err}".replace(" ", "_")]
    return sorted(m for m in sys.modules if m == "dynamics.cli" or m.startswith("dynamics.cli."))

if __name__ == "__main__":
    # maxtasksperchild=1: every module is imported in a process of its own, forked from this clean one;
    # two at a time (the machine's two cores).
    with mp.get_context("fork").Pool(2, maxtasksperchild=1) as pool:
        for name, loaded in zip(sys.argv[1:], pool.imap(probe, sys.argv[1:])):
            print(name, ",".join(loaded) or "-")
"""


def test_no_dynamics_module_outside_the_cli_loads_the_cli():
    """Each module imported on its own (a fresh process per module, forked after numpy, scipy, gyrobase and
    surrogate are loaded so that each import is cheap) loads no ``dynamics.cli*`` module."""
    names = [m for m, _ in _dynamics_modules() if m != "dynamics.__main__" and not m.startswith("dynamics.cli")]
    proc = subprocess.run([sys.executable, "-c", _IMPORT_EACH, *names], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    results = dict(line.split(" ", 1) for line in proc.stdout.splitlines())
    assert set(results) == set(names), proc.stderr[-2000:]
    assert {m: v for m, v in results.items() if v != "-"} == {}


# ---------------------------------------------------------------------------------------------------
# The floor: gyrobase imports only the standard library (so none of fem, surrogate, dynamics)
# ---------------------------------------------------------------------------------------------------

GYROBASE = Path(__file__).resolve().parents[1] / "gyrobase"


def test_gyrobase_imports_only_the_standard_library_and_itself():
    """AST of every gyrobase module, at any depth: each import names a standard-library module or gyrobase."""
    bad = []
    for path in sorted(GYROBASE.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                     [node.module or ""] if isinstance(node, ast.ImportFrom) and not node.level else [])
            bad += [f"{path.relative_to(GYROBASE.parent)}:{node.lineno} imports {n}" for n in names
                    if n.split(".")[0] not in sys.stdlib_module_names and n.split(".")[0] not in ("gyrobase", "__future__")]
    assert bad == [], "\n".join(bad)


def test_gyrobase_loads_none_of_the_three_packages_nor_heavy_libraries():
    """Every gyrobase module imported, and a device read, in a fresh process: none of fem, surrogate,
    dynamics, numpy, scipy, scikit-fem, scikit-learn or matplotlib is loaded."""
    modules = sorted(f"gyrobase.{p.stem}" for p in GYROBASE.glob("*.py") if p.stem != "__init__")
    forbidden = ["fem", "surrogate", "dynamics", "numpy", "scipy", "skfem", "sklearn", "matplotlib"]
    code = (f"import importlib, sys; [importlib.import_module(m) for m in {modules!r}]; "
            "import gyrobase.device as d; d.load_device('zhang2022-si110').record; "
            f"bad = sorted(m for m in sys.modules if m.split('.')[0] in {forbidden!r}); "
            "print(','.join(bad)); sys.exit(1 if bad else 0)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, f"gyrobase loaded {proc.stdout.strip()} {proc.stderr[-500:]}"


def test_no_dynamics_module_imports_fem():
    """AST of every dynamics module, at any depth (function-level imports included): the device file comes
    from the floor (gyrobase.device), never from fem."""
    bad = []
    for module, path in _dynamics_modules():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                     [node.module or ""] if isinstance(node, ast.ImportFrom) and not node.level else [])
            bad += [f"{path.relative_to(DYNAMICS.parent)}:{node.lineno} imports {n}" for n in names
                    if n.split(".")[0] in ("fem", "skfem")]
    assert bad == [], "\n".join(bad)


# ---------------------------------------------------------------------------------------------------
# The service: surrogate serves stiffness only; the dynamics endpoints are built above all three
# (gyrobeam.service), and its front process stays light
# ---------------------------------------------------------------------------------------------------

SURROGATE = Path(__file__).resolve().parents[1] / "surrogate"


def test_no_surrogate_module_imports_dynamics_or_the_layer_above():
    """AST of every surrogate module, at any depth: no import of dynamics, fem or gyrobeam (the service
    with the dynamics endpoints is gyrobeam.service, built on surrogate.service, never the other way)."""
    bad = []
    for path in sorted(SURROGATE.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                     [node.module or ""] if isinstance(node, ast.ImportFrom) and not node.level else [])
            bad += [f"{path.relative_to(SURROGATE.parent)}:{node.lineno} imports {n}" for n in names
                    if n.split(".")[0] in ("dynamics", "fem", "gyrobeam")]
    assert bad == [], "\n".join(bad)


def test_the_service_front_process_loads_no_dynamics():
    """Building the whole service (stiffness and dynamics endpoints) loads no dynamics module: its work
    runs in the work processes (gyrobeam.service_work), so the front process starts quickly."""
    code = ("import sys, tempfile; from gyrobeam.service import create_app; "
            "from surrogate.service_work import ServiceSettings; "
            "create_app(ServiceSettings(store=tempfile.mkdtemp())).openapi(); "
            "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('dynamics', 'fem', 'skfem')); "
            "print(','.join(bad)); sys.exit(1 if bad else 0)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, f"the service loaded {proc.stdout.strip()} {proc.stderr[-500:]}"
