"""A test module that starts a real-time run is marked serial, so that tools/test runs it alone.

tools/test runs the rest of the main suite two at a time; a real-time run beside another
test loses CPU to it, and the verdict, rightly, puts the misses on the controller.
"""

from __future__ import annotations

import ast
from pathlib import Path

from hilrig.paths import PROJECT_DIR


def _marks(tree: ast.Module) -> set[str]:
    """The marker names of a module's `pytestmark`."""
    names: set[str] = set()
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(getattr(t, "id", None) == "pytestmark" for t in node.targets):
            names |= {n.attr for n in ast.walk(node.value) if isinstance(n, ast.Attribute) and n.attr != "mark"}
    return names


def _runs_in_real_time(tree: ast.Module) -> bool:
    """The module names the real-time mode, as the rig's command line and run_rig spell it."""
    return any(isinstance(n, ast.Constant) and n.value == "realtime" for n in ast.walk(tree))


def test_every_module_that_runs_in_real_time_is_marked_serial():
    unmarked = []
    for path in sorted((PROJECT_DIR / "tests").glob("test_*.py")):
        if path.name == Path(__file__).name:  # its own example below is not a run
            continue
        tree = ast.parse(path.read_text())
        if _runs_in_real_time(tree) and "serial" not in _marks(tree):
            unmarked.append(path.name)
    assert not unmarked, f"add `pytestmark = pytest.mark.serial` to: {', '.join(unmarked)}"


def test_the_check_sees_a_real_time_run_and_a_mark():
    run = ast.parse('run_rig(sc, "realtime", bus, out)')
    marked = ast.parse("pytestmark = [pytest.mark.slow, pytest.mark.serial]")
    assert _runs_in_real_time(run) and not _runs_in_real_time(marked)
    assert _marks(marked) == {"slow", "serial"} and _marks(run) == set()
