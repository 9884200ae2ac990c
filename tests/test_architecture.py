"""The package layout the README's "Architecture" section describes: one dispatch layer,
no import cycles, one file writer, every family with a kernel module of the same name."""

import ast
import re
from pathlib import Path

import quatkit

PKG = Path(quatkit.__file__).parent


def _sources():
    return sorted(p for p in PKG.rglob("*.py") if "__pycache__" not in p.parts)


def _module_name(path: Path) -> str:
    rel = path.relative_to(PKG.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _imports(path: Path) -> set[str]:
    """The quatkit modules ``path`` imports at module level (not inside functions)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    name = _module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in tree.body:
        if isinstance(node, ast.If):  # TYPE_CHECKING blocks do not run
            continue
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.startswith("quatkit")}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            if mod.startswith("quatkit"):
                found.add(mod)
                for a in node.names:  # "from . import x" may name a module
                    if (PKG.parent / (mod + "." + a.name).replace(".", "/")).with_suffix(
                        ".py"
                    ).exists() or (PKG.parent / (mod + "." + a.name).replace(".", "/")).is_dir():
                        found.add(mod + "." + a.name)
    return found


def test_no_import_cycles_at_module_level():
    graph = {_module_name(p): _imports(p) for p in _sources()}
    # a module importing its own package's __init__ is how Python loads it, not a cycle
    for mod, deps in graph.items():
        graph[mod] = {d for d in deps if d in graph and not mod.startswith(d + ".") and d != mod}
    state: dict[str, int] = {}
    path: list[str] = []

    def visit(m):
        state[m] = 1
        path.append(m)
        for d in sorted(graph[m]):
            if state.get(d) == 1:
                raise AssertionError("import cycle: " + " -> ".join(path[path.index(d) :] + [d]))
            if d not in state:
                visit(d)
        path.pop()
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m)


def test_only_the_dispatch_layer_picks_a_kernel_variant():
    pattern = re.compile(r"\.(serial|parallel)\b\s*\(|\.pick\(")
    offenders = []
    for p in _sources():
        rel = p.relative_to(PKG).as_posix()
        if rel in ("_dispatch.py", "_kernels/_jit.py"):
            continue
        for i, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1):
            if pattern.search(line) and not line.lstrip().startswith("#"):
                offenders.append(f"{rel}:{i}: {line.strip()}")
    assert not offenders, "\n".join(offenders)


def test_one_file_writer():
    offenders = []
    for p in _sources():
        rel = p.relative_to(PKG).as_posix()
        if rel == "_files.py":
            continue
        text = p.read_text(encoding="utf-8")
        if "mkstemp" in text or "os.replace(" in text:
            offenders.append(rel)
    assert not offenders, offenders


def test_every_family_has_a_kernel_module_of_the_same_name():
    for family in ("algebra", "rotation", "euler", "interpolate", "bench"):
        public = PKG / f"{family}.py"
        if not public.exists():
            public = PKG / family / "__init__.py"
        kernels = PKG / "_kernels" / f"{family}.py"
        if not kernels.exists():
            kernels = PKG / "_kernels" / family / "__init__.py"
        assert public.exists() and kernels.exists(), family
    for name in ("elementwise", "tracks", "motion"):
        assert (PKG / "interpolate" / f"{name}.py").exists()
        assert (PKG / "_kernels" / "interpolate" / f"{name}.py").exists()


def test_top_level_private_modules_are_the_shared_ones():
    private = sorted(p.stem for p in PKG.glob("_*.py") if p.stem not in ("__init__", "__main__"))
    assert private == ["_cli_tools", "_dispatch", "_files", "_pool", "_validate"], private


def test_the_lazy_export_table_matches_each_family():
    import importlib

    for family, names in quatkit._EXPORTS.items():
        mod = importlib.import_module(f"quatkit.{family}")
        assert tuple(mod.__all__) == names, family
        for name in names:
            assert getattr(quatkit, name) is getattr(mod, name)
