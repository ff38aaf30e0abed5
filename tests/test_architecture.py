"""The package's shape: its module graph has no cycle (imports at module level)."""

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parent.parent / "src" / "ntrailer"


def _module(path: Path) -> str:
    rel = path.relative_to(SRC.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _imports(path: Path) -> set[str]:
    """The package's modules that ``path`` imports at module level (not in functions, nor
    under ``if TYPE_CHECKING``)."""
    me = _module(path)
    package = me if path.name == "__init__.py" else me.rsplit(".", 1)[0]
    out: set[str] = set()
    tree = ast.parse(path.read_text())
    for node in tree.body:
        if isinstance(node, ast.ImportFrom) and node.level:
            base = package.split(".")
            base = base[: len(base) - (node.level - 1)]
            target = ".".join(base + ([node.module] if node.module else []))
            if node.module is None:
                out.update(f"{target}.{a.name}" for a in node.names)
            else:
                out.add(target)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.startswith("ntrailer."))
    return out


def graph() -> dict[str, set[str]]:
    modules = {_module(p): p for p in SRC.rglob("*.py")}
    return {m: {i for i in _imports(p) if i in modules and i != m} for m, p in modules.items()}


def test_the_module_graph_has_no_cycle():
    g = graph()
    # a package's __init__ may re-export its modules: edges from a package to its own
    # submodules are the flat public API, not a dependency of theirs
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m: str) -> None:
        state[m] = 1
        stack.append(m)
        for d in sorted(g[m]):
            if d.startswith(m + "."):
                continue
            if state.get(d) == 1:
                raise AssertionError("import cycle: " + " -> ".join(stack[stack.index(d) :] + [d]))
            if d not in state:
                visit(d)
        stack.pop()
        state[m] = 2

    for m in sorted(g):
        if m not in state:
            visit(m)


def test_a_module_over_800_lines_says_why_in_its_docstring():
    """Issue 21: no module above 800 lines without a reason given in its docstring."""
    long = []
    for p in sorted(SRC.rglob("*.py")):
        if p.name == "_offsets.py":  # generated
            continue
        text = p.read_text()
        doc = ast.get_docstring(ast.parse(text)) or ""
        if text.count("\n") > 800 and "Why one module" not in doc:
            long.append(f"{p.relative_to(SRC)}: {text.count(chr(10))} lines")
    assert not long, "\n".join(long)
