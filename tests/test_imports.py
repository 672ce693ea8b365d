"""No import circle: the modules' imports (lazy ones inside functions and TYPE_CHECKING ones
included), read with ``ast``, form no strongly connected component of more than one module."""

import ast
from pathlib import Path

ROOT = Path(__file__).parent.parent
#: Package folder -> the module name it installs as (pyproject's package-dir).
PACKAGES = {"erl_sb3": ROOT / "erl_sb3", "erl_sb3.rewards": ROOT / "rewards"}


def modules() -> dict[str, Path]:
    found = {}
    for base, folder in PACKAGES.items():
        for path in folder.rglob("*.py"):
            parts = list(path.relative_to(folder).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            found[".".join([base, *parts])] = path
    return found


def import_graph() -> dict[str, set[str]]:
    """{module: the project modules it imports}; ``from a import b`` counts ``a.b`` when that is a
    module, else ``a``."""
    mods = modules()

    def owner(name: str) -> str | None:
        while name:
            if name in mods:
                return name
            name = name.rpartition(".")[0]
        return None

    graph: dict[str, set[str]] = {}
    for name, path in mods.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        targets = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                targets |= {owner(a.name) for a in node.names}
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    up = package.split(".")[: len(package.split(".")) - node.level + 1]
                    base = ".".join([*up, *([node.module] if node.module else [])])
                targets |= {owner(f"{base}.{a.name}") or owner(base) for a in node.names}
        graph[name] = {t for t in targets if t is not None and t != name}
    return graph


def circles(graph: dict[str, set[str]]) -> list[frozenset[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on_stack, found = {}, {}, [], set(), []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = set()
            while not component or w != v:
                w = stack.pop()
                on_stack.discard(w)
                component.add(w)
            if len(component) > 1:
                found.append(frozenset(component))

    for v in graph:
        if v not in index:
            visit(v)
    return found


def test_the_reader_finds_a_circle_when_there_is_one():
    assert circles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [frozenset("abc")]
    assert circles({"a": {"b"}, "b": set()}) == []


def test_no_import_circle():
    graph = import_graph()
    assert "erl_sb3.utils.errors" in graph and "erl_sb3.rewards.base" in graph  # both packages are read
    assert "erl_sb3.merl.learners" in graph["erl_sb3.merl.merl"]
    assert circles(graph) == []


def test_the_ea_never_imports_merl_and_utils_are_leaves():
    graph = import_graph()
    ea = {m: deps for m, deps in graph.items() if m.startswith("erl_sb3.ea")}
    assert ea and not {d for deps in ea.values() for d in deps if d.startswith("erl_sb3.merl")}
    utils = {m: deps for m, deps in graph.items() if m.startswith("erl_sb3.utils")}
    assert "erl_sb3.utils.cli" in utils
    assert {m: deps - set(utils) for m, deps in utils.items() if deps - set(utils)} == {}


#: The domains' own modules: the core reaches a domain only through the protocol and the registry.
DOMAIN_MODULES = ("erl_sb3.domains.mopbs", "erl_sb3.domains.vmas", "erl_sb3.sim", "erl_sb3.envs")


def test_the_core_imports_no_domain():
    graph = import_graph()
    core = {
        m: deps for m, deps in graph.items() if m.startswith(("erl_sb3.ea", "erl_sb3.dqn", "erl_sb3.merl"))
    }
    assert "erl_sb3.merl.merl" in core and "erl_sb3.domains.base" in graph
    imported = {m: sorted(d for d in deps if d.startswith(DOMAIN_MODULES)) for m, deps in core.items()}
    assert {m: d for m, d in imported.items() if d} == {}
    assert "erl_sb3.domains.base" in graph["erl_sb3.ea.evaluation"]  # the protocol is what it reads


def test_the_moved_modules_still_import_and_say_where_they_went():
    import importlib

    import pytest

    from erl_sb3.domains.mopbs import homing, state_archive
    from erl_sb3.utils import imports

    imports._warned.clear()
    with pytest.warns(
        DeprecationWarning, match="erl_sb3.dqn.homing.homing_vector moved to erl_sb3.domains.mopbs.homing"
    ):
        assert importlib.import_module("erl_sb3.dqn.homing").homing_vector is homing.homing_vector
    with pytest.warns(DeprecationWarning, match="StateArchive moved to erl_sb3.domains.mopbs.state_archive"):
        assert importlib.import_module("erl_sb3.ea.archive").StateArchive is state_archive.StateArchive


def test_the_old_names_of_mopbs_modules_are_those_modules():
    import importlib

    for old, new in [
        ("erl_sb3.sim", "erl_sb3.domains.mopbs"),
        ("erl_sb3.envs", "erl_sb3.domains.mopbs.envs"),
    ]:
        package = importlib.import_module(new)
        for name in [
            "",
            *(f".{p.stem}" for p in Path(package.__file__).parent.glob("*.py") if p.stem != "__init__"),
        ]:
            if name:
                assert importlib.import_module(old + name) is importlib.import_module(new + name), old + name
    from erl_sb3.envs import MOPBSEnv
    from erl_sb3.sim import MOPBSSimulator

    assert MOPBSEnv.__module__ == "erl_sb3.domains.mopbs.envs.mopbs_env"
    assert MOPBSSimulator.__module__ == "erl_sb3.domains.mopbs.core"
