"""The import graph of the packages: no cycle, layers that import one way, imports inside functions
only for optional dependencies, no private name used across modules; and no module too long.

The graph is read from the source (``ast``), so it sees every import, also those inside functions,
whether or not they run.
"""
import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("plant_fmu", "controller_fmu", "cosim", "fmu_src")
# the slave scripts of the FMUs import their helper modules as top-level modules (pythonfmu bundles
# them so); they are fmu_src's
FMU_MODULES = {path.stem: f"fmu_src.{path.stem}" for path in (ROOT / "fmu_src").glob("*.py")}

#: What each layer may import from the project (prefixes), bottom up.
ALLOWED = {
    "plant_fmu": ("plant_fmu",),
    "controller_fmu": ("controller_fmu", "plant_fmu"),
    "fmu_src": ("fmu_src", "plant_fmu", "controller_fmu"),
    "cosim.errors": (),
    # fmu_src: the FMU adapters that cosim.fmi.build and cosim.fmi.native_fmu package
    "cosim.fmi": ("cosim.fmi", "cosim.errors", "plant_fmu", "controller_fmu", "fmu_src"),
    "cosim.analysis": ("cosim.analysis", "cosim.errors", "plant_fmu", "controller_fmu"),
    "cosim.thesis": ("cosim.thesis", "cosim.analysis", "cosim.fmi", "cosim.errors", "plant_fmu", "controller_fmu"),
    "cosim.cli": ("cosim", "plant_fmu", "controller_fmu"),
    "cosim.__main__": ("cosim.cli",),
    "cosim": (),
}
#: Third-party modules that may be imported inside a function: optional (the test extra's engines),
#: or needed by one path only and not to be required of every host that runs our FMUs (python-control
#: for the emulated digital designs, slycot for the model reduction, pythonfmu's builder, matplotlib for
#: figures).
OPTIONAL = ("ecospy", "libcosimpy", "matplotlib", "pythonfmu", "control", "slycot", "distributed", "dask.distributed")


def _module_name(path):
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _project_modules():
    modules = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            if "__pycache__" not in path.parts:
                modules[_module_name(path)] = path
    return modules


MODULES = _project_modules()


def _resolve(module, node):
    """Absolute names an import node brings in (relative imports resolved)."""
    if isinstance(node, ast.Import):
        return [alias.name for alias in node.names]
    base = node.module or ""
    if node.level:
        package = module.split(".")
        if not MODULES[module].name == "__init__.py":
            package = package[:-1]
        package = package[: len(package) - (node.level - 1)]
        base = ".".join(package + ([base] if base else []))
    # "from package import module" imports the module if it is one
    names = [f"{base}.{alias.name}" if f"{base}.{alias.name}" in MODULES else base for alias in node.names]
    return names


def _imports(module):
    """(name, inside a function?) of every import of the module, project names canonical."""
    tree = ast.parse(MODULES[module].read_text(), filename=str(MODULES[module]))
    found = []

    def visit(node, in_function):
        for child in ast.iter_child_nodes(node):
            inner = in_function or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
            if isinstance(child, (ast.Import, ast.ImportFrom)):
                for name in _resolve(module, child):
                    top = name.split(".")[0]
                    if module.startswith("fmu_src") and top in FMU_MODULES:
                        name = FMU_MODULES[top]
                    found.append((name, inner))
            visit(child, inner)

    visit(tree, False)
    return found


def _project(name):
    return name.split(".")[0] in PACKAGES


def _owner(module):
    """The layer (key of ALLOWED) a module belongs to: the longest matching prefix."""
    candidates = [layer for layer in ALLOWED if module == layer or module.startswith(layer + ".")]
    return max(candidates, key=len)


def _graph():
    graph = {}
    for module in MODULES:
        targets = set()
        for name, _ in _imports(module):
            if _project(name):
                # the deepest project module that the name is, or lies in
                while name not in MODULES and "." in name:
                    name = name.rsplit(".", 1)[0]
                if name in MODULES and name != module:
                    targets.add(name)
        graph[module] = targets
    return graph


def test_the_graph_is_read():
    graph = _graph()
    assert "cosim.fmi.master" in graph["cosim.thesis.experiments"]
    assert "controller_fmu.design" in graph["controller_fmu.manipulator"]
    assert len(graph) > 40


def test_the_import_graph_has_no_cycle():
    graph = _graph()
    state = {}
    cycles = []

    def walk(node, path):
        state[node] = "open"
        for target in sorted(graph[node]):
            if state.get(target) == "open":
                cycles.append(path[path.index(target):] + [target])
            elif target not in state:
                walk(target, path + [target])
        state[node] = "done"

    for module in sorted(graph):
        if module not in state:
            walk(module, [module])
    assert not cycles, "import cycles: " + "; ".join(" -> ".join(cycle) for cycle in cycles)


@pytest.mark.parametrize("module", sorted(MODULES))
def test_imports_point_one_way(module):
    layer = _owner(module)
    wrong = sorted(
        name for name, _ in _imports(module)
        if _project(name) and not any(name == allowed or name.startswith(allowed + ".") for allowed in ALLOWED[layer])
        and not (layer == "cosim" and name.startswith("cosim."))  # a package's own __init__ docstring links
    )
    assert not wrong, f"{module} ({layer}) imports {wrong}; allowed: {ALLOWED[layer]}"


@pytest.mark.parametrize("module", sorted(MODULES))
def test_imports_inside_functions_are_optional_dependencies_only(module):
    inner = sorted(
        name for name, in_function in _imports(module)
        if in_function and not any(name == allowed or name.startswith(allowed + ".") for allowed in OPTIONAL)
    )
    assert not inner, f"{module} imports inside a function: {inner} (only {OPTIONAL} may be)"


#: The longest a product module may be [lines]: past it a module does more than one job.
MAX_MODULE_LINES = 700


def _is_private(name):
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def _private_uses(module, source=None):
    """(line, what) for each private name of another project module that ``module`` uses: imported
    (``from m import _x``, ``import m._x``) or read as an attribute of an imported module (``m._x``).
    ``source``: the module's text, default its file's."""
    source = MODULES[module].read_text() if source is None else source
    tree = ast.parse(source, filename=str(MODULES[module]))
    uses, aliases = [], set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            names = _resolve(module, node)
            if not any(_project(name) or name.split(".")[0] in FMU_MODULES for name in names):
                continue
            path = (node.module or "").split(".")
            for alias in node.names:
                if _is_private(alias.name) or any(_is_private(part) for part in path):
                    uses.append((node.lineno, f"from {'.' * node.level}{node.module or ''} import {alias.name}"))
                aliases.add(alias.asname or alias.name)
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if not (_project(alias.name) or alias.name.split(".")[0] in FMU_MODULES):
                    continue
                if any(_is_private(part) for part in alias.name.split(".")):
                    uses.append((node.lineno, f"import {alias.name}"))
                aliases.add(alias.asname or alias.name.split(".")[0])
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and _is_private(node.attr):
            root = node.value
            while isinstance(root, ast.Attribute):
                root = root.value
            if isinstance(root, ast.Name) and root.id in aliases:
                uses.append((node.lineno, ast.unparse(node)))
    return sorted(uses)


def test_the_private_import_check_sees_one():
    """The check below, on a module text written to break the rule (it must not pass by seeing nothing)."""
    source = ("from controller_fmu.design import _pad_degree\nfrom .poles import _format\nimport numpy as np\n"
              "import armcosim_fmi_support as fmi\nfmi._INPUT\nnp._private\nfmi.__doc__\n")
    found = [what for _, what in _private_uses("controller_fmu.manipulator", source)]
    assert found == ["from controller_fmu.design import _pad_degree", "from .poles import _format", "fmi._INPUT"]


@pytest.mark.parametrize("module", sorted(MODULES))
def test_no_module_uses_a_private_name_of_another(module):
    """What another module needs is public (with a docstring); ``_name`` stays inside its module."""
    uses = _private_uses(module)
    assert not uses, f"{module} uses private names of other modules: " + "; ".join(
        f"line {line}: {what}" for line, what in uses)


@pytest.mark.parametrize("module", sorted(MODULES))
def test_no_module_is_longer_than_the_limit(module):
    lines = len(MODULES[module].read_text().splitlines())
    assert lines <= MAX_MODULE_LINES, f"{module} has {lines} lines (at most {MAX_MODULE_LINES}): give its jobs modules"
