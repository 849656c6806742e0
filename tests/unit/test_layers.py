"""The import rules the tree keeps (issue 19), read from the source with ast (imports inside
functions count: they hide the graph, they do not remove an edge). The layers:

- offboard/ (outside app/ and commands/): the library. Its core (controllers, model, rotations,
  missions, airframe, mixer, metrics, config) is pure: it imports no other part of the project
  and no I/O (MAVSDK, pymavlink, asyncio, sockets, processes, threads);
- offboard/app/: the flying app (one flight, the loop, the link, safety, authority, output);
- offboard/commands/: one module per command of offboard.cli.COMMANDS, and nothing else;
- sim/: the bundled vehicle; tools/: the link fault proxy, hostile input, a serial line, the
  simulated pilot, conformance, the timing floor.

Rules: no import cycle; the library and the app import no command; a command imports no other
command (what two commands share lives in the library or the app); the app imports neither the
simulator nor the tools, so nothing of sim/ or tools/ ships into a flight.

KNOWN lists where the tree still breaks a rule, each with its reason; the test also fails when
one of them is gone (then strike it here), so the list only shrinks."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

#: the library core: pure (no I/O, no clock), what a controller, model or mission needs
CORE = ("offboard/control", "offboard/mission", "offboard/model.py", "offboard/rotation.py",
        "offboard/types.py", "offboard/airframe.py", "offboard/allocation.py",
        "offboard/metrics.py", "offboard/lookahead.py", "offboard/config.py")
#: what the core may not import: I/O and concurrency
IO = ("mavsdk", "pymavlink", "asyncio", "socket", "subprocess", "threading", "multiprocessing")
#: (module, what it imports): known breaks of the core rule, to be moved out
KNOWN = {
    # rmse() also takes a flight.csv path and reads it
    ("offboard/metrics.py", "offboard.log"),
}


def _modules() -> dict[str, Path]:
    out = {}
    for f in sorted([*ROOT.glob("offboard/**/*.py"), *ROOT.glob("sim/**/*.py"),
                     *ROOT.glob("tools/**/*.py")]):
        name = ".".join(f.relative_to(ROOT).with_suffix("").parts)
        out[name.removesuffix(".__init__")] = f
    return out


MODULES = _modules()


def _imports(path: Path) -> set[str]:
    """Every module path imported anywhere in the file (absolute imports; `from a import b`
    counts a.b when b is a module)."""
    names = set()
    for n in ast.walk(ast.parse(path.read_text())):
        if isinstance(n, ast.Import):
            names |= {a.name for a in n.names}
        elif isinstance(n, ast.ImportFrom) and n.module and n.level == 0:
            subs = {f"{n.module}.{a.name}" for a in n.names if f"{n.module}.{a.name}" in MODULES}
            names |= subs or {n.module}  # `from offboard import model` is offboard.model
    return names


def _project(name: str) -> str | None:
    """The project module an import name resolves to (its longest known prefix), or None."""
    while name and name not in MODULES:
        name = name.rpartition(".")[0]
    return name or None


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan, iterative)."""
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = counter[0]
        counter[0] += 1
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            w = next(it, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = counter[0]
                    counter[0] += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(graph[w]))))
                elif w in on:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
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
    return out


def _in_core(path: Path) -> bool:
    rel = path.relative_to(ROOT).as_posix()
    return any(rel == c or rel.startswith(c + "/") for c in CORE)


def test_no_import_cycle():
    graph = {}
    for name, path in MODULES.items():
        deps = {_project(m) for m in _imports(path)} - {None, name}
        # a package's __init__ is imported with its modules: not an edge back to them
        graph[name] = {d for d in deps if not name.startswith(d + ".")}
    assert _cycles(graph) == []


def test_the_core_imports_no_app_command_simulator_or_io():
    found = set()
    for path in MODULES.values():
        if not _in_core(path):
            continue
        rel = path.relative_to(ROOT).as_posix()
        for m in _imports(path):
            target = _project(m)
            if target is not None:
                if not _in_core(MODULES[target]):
                    found.add((rel, target))
            elif m.split(".")[0] in IO:
                found.add((rel, m))
    assert found - KNOWN == set(), sorted(found - KNOWN)
    assert KNOWN - found == set(), f"gone, strike from KNOWN: {sorted(KNOWN - found)}"


def _layer(name: str) -> str:
    """"command", "app", "library", "sim" or "tools" for a module name."""
    if name.startswith("offboard.commands"):
        return "command"
    if name.startswith("offboard.app"):
        return "app"
    return "library" if name.startswith("offboard") else name.split(".")[0]


def _edges():
    for name, path in MODULES.items():
        for t in {_project(m) for m in _imports(path)} - {None, name}:
            yield name, t


def test_the_flight_path_never_imports_the_simulator_or_the_tools():
    seen, todo = set(), ["offboard.app.flight"]
    while todo:
        name = todo.pop()
        if name not in seen:
            seen.add(name)
            todo += [t for t in map(_project, _imports(MODULES[name])) if t and t not in seen]
    assert len(seen) > 20  # the closure was walked: the app, the link, the controllers
    assert sorted(m for m in seen if _layer(m) in ("sim", "tools", "command")) == []


def test_the_app_imports_no_command_simulator_or_tool():
    bad = sorted((a, b) for a, b in _edges()
                 if _layer(a) == "app" and _layer(b) in ("command", "sim", "tools"))
    assert bad == []


def test_the_library_imports_no_command_or_app():
    bad = sorted((a, b) for a, b in _edges()
                 if _layer(a) == "library" and _layer(b) in ("command", "app")
                 and a != "offboard.cli")  # the dispatcher imports each command by name
    assert bad == []


def test_each_command_is_one_module_and_imports_no_other():
    from offboard.cli import COMMANDS, command_module

    commands = {command_module(c) for c in COMMANDS}
    modules = {n for n in MODULES if _layer(n) == "command" and n != "offboard.commands"}
    assert modules == commands  # every command has its module, every module is a command
    bad = sorted((a, b) for a, b in _edges()
                 if a in commands and b in commands)
    assert bad == []


def test_the_rules_catch_what_they_name(tmp_path):
    """The checks themselves: a cycle is found, an I/O import in the core is found."""
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    f = tmp_path / "m.py"
    f.write_text("def f():\n    import asyncio\n    from offboard.commands.fly import fly\n")
    assert {"asyncio", "offboard.commands.fly"} <= _imports(f)
    assert [_layer(n) for n in ("offboard.commands.fly", "offboard.app.flight", "offboard.model",
                                "sim.vehicle", "tools.linkfault")] == \
        ["command", "app", "library", "sim", "tools"]
