"""The package's import graph has no cycle (lazy, function-level imports included)."""

from pathlib import Path

from reuse.workflow.codeversion import imports

REPO = Path(__file__).resolve().parent.parent


def _graph():
    mods = {}
    for p in (REPO / "reuse").rglob("*.py"):
        name = ".".join(p.relative_to(REPO).with_suffix("").parts)
        mods[name.removesuffix(".__init__")] = p
    # a module's parent packages are imported with it by Python itself: not an edge
    return {m: {i for i in imports(m, p) if i in mods and i != m and not m.startswith(i + ".")}
            for m, p in mods.items()}


def _cycle(graph):
    state, path = {}, []

    def visit(u):
        state[u] = "open"
        path.append(u)
        for v in sorted(graph[u]):
            if state.get(v) == "open":
                return path[path.index(v):] + [v]
            if v not in state and (found := visit(v)):
                return found
        path.pop()
        state[u] = "done"
        return None

    for m in sorted(graph):
        if m not in state and (found := visit(m)):
            return found
    return None


def test_no_import_cycle():
    graph = _graph()
    assert "reuse.exploration.explore" in graph and "reuse.exploration.reuse" not in graph["reuse.exploration.explore"]
    assert _cycle(graph) is None, " -> ".join(_cycle(graph))


def test_the_cycle_finder_finds_one():
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": set()}) is None
