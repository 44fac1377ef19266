"""The house's import rules (DESIGN §2, docs/design.md "Layout"): no import cycle anywhere in
erci/, siblings included, counting imports inside functions; analysis/ hides no sibling
behind ``except ImportError``; the public replay is a plain attribute of the package that
exports it, and the replay is built from config objects."""

from __future__ import annotations

import ast
import inspect
import subprocess
import sys
from pathlib import Path

import erci

ROOT = Path(erci.__file__).resolve().parent


def module_name(path: Path) -> str:
    rel = path.relative_to(ROOT.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def erci_imports(path: Path, modules: set[str]) -> set[str]:
    """The erci modules ``path`` imports, at any depth of its code (``from a import b`` counts
    as ``a.b`` when that is a module, else ``a``)."""
    tree = ast.parse(path.read_text())
    me = module_name(path)
    package = me if path.name == "__init__.py" else me.rpartition(".")[0]
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.split(".")[0] == "erci"}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:  # relative: up node.level - 1 packages from this one
                up = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(up + ([base] if base else []))
            if base.split(".")[0] != "erci":
                continue
            for a in node.names:
                out.add(f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base)
    return {m for m in out if m in modules and m != me}


def graph() -> dict[str, set[str]]:
    files = [p for p in ROOT.rglob("*.py") if "__pycache__" not in p.parts]
    modules = {module_name(p) for p in files}
    return {module_name(p): erci_imports(p, modules) for p in files}


def cycles(g: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []
    sys.setrecursionlimit(10_000)

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(g.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(g):
        if v not in index:
            visit(v)
    return out


def test_the_cycle_finder_finds_a_planted_cycle():
    g = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert cycles(g) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_cycle_in_erci():
    g = graph()
    assert "erci.analysis.table1" in g["erci.analysis.tables"]  # the reader sees real imports
    assert cycles(g) == []


def test_analysis_hides_no_sibling_behind_except_importerror():
    bad = []
    for path in (ROOT / "analysis").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ExceptHandler) and "ImportError" in ast.unparse(node.type or ast.Name("")):
                bad.append(f"{path.name}:{node.lineno}")
    assert bad == []


def test_the_public_replay_is_a_plain_attribute_and_the_sampler_takes_the_config():
    import erci.api
    from erci.replay import make_sampler

    assert "CausalReplay" in vars(erci.api) and not hasattr(erci.api, "__getattr__")
    params = inspect.signature(make_sampler).parameters
    assert len(params) <= 5 and next(iter(params)) == "buffer"


def test_importing_the_causal_module_imports_no_torch():
    code = "import sys, erci.causal, erci.causal.discovery.gfci, erci.analysis.verdict; print('torch' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
