"""The package's shape: folders in one declared order, no import circle, small modules, a
ROS-free core.

Read statically from the sources (every ``import`` statement, at any depth, including
those under ``TYPE_CHECKING`` and inside functions), so a lazy import cannot hide a
circle or a folder importing a later one.
"""
import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / 'i2c_ros'
MAX_LINES = 500
ROS_MODULES = ('rclpy', 'rcl_interfaces', 'sensor_msgs', 'std_msgs', 'trajectory_msgs',
               'diagnostic_msgs', 'builtin_interfaces', 'rosgraph_msgs', 'lifecycle_msgs',
               'visualization_msgs', 'geometry_msgs')
ROS_GLUE = ('i2c_ros.ros', 'i2c_ros.commands.replay')
LAYERS = ('numerics', 'tasks', 'engines', 'inference', 'solver', 'baselines', 'wire', 'planner',
          'execution', 'bag', 'analysis', 'ros', 'evaluation', 'commands', 'reliability')
"""The folders of ``i2c_ros`` in the order they may import each other: a module imports
from its own folder or an earlier one (docs/design.md says what each holds)."""
TOP = ('i2c_ros', 'i2c_ros.cli')
"""The modules at the top: the package's public API and the console script."""


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix('').parts
    return '.'.join(parts[:-1] if parts[-1] == '__init__' else parts)


def _imports(path: Path, modules: set[str]) -> set[str]:
    """The package modules ``path`` imports (a name imported from a package counts as its
    submodule when there is one)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module] + [f'{node.module}.{a.name}' for a in node.names]
        else:
            continue
        if isinstance(node, ast.ImportFrom) and any(n in modules for n in names[1:]):
            names = names[1:]  # ``from pkg import submodule`` imports the submodule
        for name in names:
            while name and name not in modules:
                name = name.rpartition('.')[0]
            if name:
                found.add(name)
    return found


def _graph() -> dict[str, set[str]]:
    paths = {_module_name(p): p for p in PACKAGE.rglob('*.py')}
    modules = set(paths)
    return {m: _imports(p, modules) - {m} for m, p in paths.items()}


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import circle among modules that are not packages' ``__init__``, or None."""
    inits = {m for m in graph if (PACKAGE.parent / m.replace('.', '/') / '__init__.py').exists()}
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m: str) -> list[str] | None:
        state[m] = 1
        stack.append(m)
        for n in sorted(graph[m] - inits):
            if state.get(n) == 1:
                return stack[stack.index(n):] + [n]
            if n not in state:
                found = visit(n)
                if found:
                    return found
        stack.pop()
        state[m] = 2
        return None

    for m in sorted(set(graph) - inits):
        if m not in state:
            found = visit(m)
            if found:
                return found
    return None


def _layer(module: str) -> int:
    """The position of ``module``'s folder in :data:`LAYERS` (the top modules come last)."""
    if module in TOP:
        return len(LAYERS)
    return LAYERS.index(module.split('.')[1])


def _backward(graph: dict[str, set[str]]) -> list[str]:
    """Every import of a module from a later layer, as ``importer -> imported``."""
    return [f'{m} -> {n}' for m, deps in sorted(graph.items()) for n in sorted(deps)
            if _layer(n) > _layer(m)]


def test_every_module_is_in_a_declared_folder():
    strays = [m for m in _graph() if m not in TOP and m.split('.')[1] not in LAYERS]
    assert not strays, f'modules outside the declared folders: {strays}'


def test_folders_import_only_earlier_folders():
    assert not _backward(_graph()), _backward(_graph())


def test_the_layer_check_sees_an_import_from_a_later_folder():
    graph = {'i2c_ros.tasks.task': {'i2c_ros.solver.i2c'}, 'i2c_ros.solver.i2c': set()}
    assert _backward(graph) == ['i2c_ros.tasks.task -> i2c_ros.solver.i2c']
    assert _backward({'i2c_ros.ros.node': {'i2c_ros.tasks.task'}}) == []


def test_the_import_graph_has_no_circle():
    assert _cycle(_graph()) is None, ' -> '.join(_cycle(_graph()) or [])


def test_the_circle_finder_finds_a_circle():
    assert _cycle({'a': {'b'}, 'b': {'c'}, 'c': {'a'}}) == ['a', 'b', 'c', 'a']
    assert _cycle({'a': {'b'}, 'b': set()}) is None


@pytest.mark.parametrize('path', sorted(PACKAGE.rglob('*.py')), ids=lambda p: p.name)
def test_modules_stay_small(path):
    lines = len(path.read_text().splitlines())
    assert lines <= MAX_LINES, f'{path.relative_to(PACKAGE.parent)}: {lines} lines'


def test_the_core_imports_no_ros():
    offenders = []
    for path in PACKAGE.rglob('*.py'):
        module = _module_name(path)
        if module.startswith(ROS_GLUE):
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else (
                [node.module] if isinstance(node, ast.ImportFrom) and node.module else [])
            offenders += [f'{module}: {n}' for n in names if n.split('.')[0] in ROS_MODULES]
    assert not offenders, offenders
