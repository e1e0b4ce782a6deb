"""The layout shows the architecture (docs/architecture.md, "Layers"): one package per
family under ``systems/`` (named as the family's module under ``diagrams/experiments/``)
plus ``systems/common``; the imports point up the layers only; no import cycle, counting
the imports inside functions; and an import inside a function is only ever of an optional
or slow third-party module (the list below, which the architecture page gives too)."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PRODUCT = ("systems", "diagrams")

#: The families whose kernels another family calls: the documents build on each other
#: (the damped least-squares inverse of Chiaverini et al. is DRRAC's and the CLIK law's).
KERNEL_DEPENDENCIES = {"resolved_acceleration": {"singularity_robust"},
                       "redundant_clik": {"singularity_robust"}}

#: The only modules imported inside a function, and why.
DEFERRED = {
    "matplotlib", "matplotlib.figure",  # ~0.3 s; a run without figures never needs it
    "IPython.core.pylabtools",          # only in a notebook (plots.show_inline)
    "scipy.signal",                     # ~0.8 s, one metric (boundary_touches)
    "tqdm",                             # only on a terminal (cli.Progress)
    "msgpack",                          # only to frame a Trussarm recording's camera
    "trimesh", "trimesh.resolvers",     # only to convert a mesh Drake cannot read
    "pyarrow", "pyarrow.parquet",       # the optional 'sweep' extra (.parquet rows)
    "dask.distributed",                 # the optional 'sweep' extra (--scheduler)
    "diagrams.simulation",              # plots: drawing a saved run needs no Drake
}


def _modules():
    out = {}
    for top in PRODUCT:
        for path in sorted((ROOT / top).rglob("*.py")):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = path
    return out


def _imports(path: Path, package: str):
    """``(module imported, line, inside a function)`` of every import of ``path``."""
    tree = ast.parse(path.read_text())
    inside = set()
    for fn in ast.walk(tree):
        if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
            inside.update(id(n) for n in ast.walk(fn) if isinstance(n, (ast.Import,
                                                                         ast.ImportFrom)))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name, node.lineno, id(node) in inside
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:  # relative
                base = ".".join(package.split(".")[:len(package.split(".")) - node.level + 1]
                                + ([base] if base else []))
            yield base, node.lineno, id(node) in inside
            for alias in node.names:  # "from systems.x import kernels": a module too
                yield f"{base}.{alias.name}", node.lineno, id(node) in inside


def _graph():
    modules = _modules()
    edges = {}
    for name, path in modules.items():
        package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
        edges[name] = {(m, line, deferred) for m, line, deferred in _imports(path, package)}
    return modules, edges


def test_systems_is_one_package_per_family_plus_common():
    family_modules = {p.stem for p in (ROOT / "diagrams" / "experiments").glob("*.py")
                      if p.stem not in ("__init__", "common")}
    flat = [p.name for p in (ROOT / "systems").glob("*.py") if p.name != "__init__.py"]
    assert flat == [], f"modules outside a package: {flat}"
    packages = {p.name for p in (ROOT / "systems").iterdir()
                if p.is_dir() and (p / "__init__.py").is_file()}
    assert packages == family_modules | {"common"}


def test_imports_point_up_the_layers_only():
    modules, edges = _graph()
    bad = []
    for name, imported in edges.items():
        top = name.split(".")[0]
        for module, line, _ in imported:
            where = f"{modules[name].relative_to(ROOT)}:{line} imports {module}"
            first = module.split(".")[0]
            if first in ("bench", "tests"):
                bad.append(where)
            if top != "systems":
                continue
            if first == "diagrams":
                bad.append(where)
            if first != "systems" or module.count(".") < 1:
                continue
            mine, theirs = name.split(".")[1], module.split(".")[1]
            if mine == "common" and theirs != "common":
                bad.append(where + " (common imports no family)")
            elif mine not in ("common", theirs) and theirs != "common" \
                    and theirs not in KERNEL_DEPENDENCIES.get(mine, ()):
                bad.append(where + " (a family imports common, itself and the kernels "
                                   "listed in KERNEL_DEPENDENCIES)")
    assert not bad, "\n".join(bad)


def test_no_import_cycle_counting_imports_inside_functions():
    modules, edges = _graph()
    graph = {name: {m for m, _, _ in imported if m in modules and m != name}
             for name, imported in edges.items()}
    # a package's __init__ imported by its own submodules is not a cycle of ours to
    # break only when the package does not import them back: counted like any edge
    state, stack, cycles = {}, [], []

    def visit(node):
        state[node] = "open"
        stack.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == "open":
                cycles.append(stack[stack.index(nxt):] + [nxt])
            elif nxt not in state:
                visit(nxt)
        stack.pop()
        state[node] = "done"

    for node in sorted(graph):
        if node not in state:
            visit(node)
    assert not cycles, "import cycles: " + "; ".join(" -> ".join(c) for c in cycles)


def test_only_optional_or_slow_modules_are_imported_inside_functions():
    modules, edges = _graph()
    found = {m for imported in edges.values() for m, _, deferred in imported if deferred}
    # "from matplotlib import pyplot" yields both "matplotlib" and "matplotlib.pyplot"
    unexpected = {m for m in found if m not in DEFERRED
                  and not any(m.startswith(d + ".") for d in DEFERRED)}
    assert not unexpected, f"imports inside functions not in DEFERRED: {sorted(unexpected)}"
    text = (ROOT / "docs" / "architecture.md").read_text()
    undocumented = {d.split(".")[0] for d in DEFERRED if d.split(".")[0] not in text}
    assert not undocumented, f"deferred imports the architecture page does not name: " \
                             f"{sorted(undocumented)}"
