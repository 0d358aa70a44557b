"""No function under hilrig/ or firmware_model/ runs over 60 lines, and no file over 500.

Counted in lines by the ast (ruff's complexity rules count branches, not lines). What is
over today is listed, each at its size now: it may shrink, never grow, and a new one may
not join (issue 32 pays them off).
"""

from __future__ import annotations

import ast

from hilrig.paths import PROJECT_DIR

MAX_FUNCTION_LINES, MAX_FILE_LINES = 60, 500

FUNCTION_DEBT = {
    "hilrig/doctor.py:findings": 64,
    "hilrig/nodes/conductor.py:__init__": 83,
    "hilrig/nodes/conductor.py:_run_realtime": 83,
    "hilrig/nodes/controller.py:__init__": 92,
    "hilrig/nodes/controller.py:handle": 114,
    "hilrig/nodes/controller.py:step": 65,
    "hilrig/nodes/plant_emulator.py:__init__": 67,
    "hilrig/nodes/plant_emulator.py:exchange": 108,
    "hilrig/nodes/sentinel.py:run_sentinel": 67,
    "hilrig/observe/channels.py:feed": 71,
    "hilrig/observe/frame_log.py:plant_share_from_log": 78,
    "hilrig/perf.py:targets": 64,
    "hilrig/perf.py:to_markdown": 109,
    "hilrig/protocol/binding.py:compile_binding": 111,
    "hilrig/run/supervisor.py:report": 141,
    "hilrig/run/supervisor.py:run": 77,
    "hilrig/verdict/checks.py:run_checks": 87,
    "hilrig/verdict/fault_checks.py:fault_checks": 69,
}
FILE_DEBT = {
    "hilrig/nodes/conductor.py": 549,
    "hilrig/nodes/controller.py": 908,
    "hilrig/nodes/plant_emulator.py": 543,
    "hilrig/perf.py": 997,
    "hilrig/protocol/binding.py": 640,
    "hilrig/run/supervisor.py": 650,
}


def _sizes() -> tuple[dict[str, int], dict[str, int]]:
    functions, files = {}, {}
    for root in ("hilrig", "firmware_model"):
        for path in sorted((PROJECT_DIR / root).rglob("*.py")):
            rel = str(path.relative_to(PROJECT_DIR))
            src = path.read_text()
            files[rel] = len(src.splitlines())
            for node in ast.walk(ast.parse(src)):
                if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.end_lineno is not None:
                    key = f"{rel}:{node.name}"
                    functions[key] = max(functions.get(key, 0), node.end_lineno - node.lineno + 1)
    return functions, files


def _over(sizes: dict[str, int], limit: int, debt: dict[str, int]) -> list[str]:
    return [f"{k}: {n} lines" for k, n in sorted(sizes.items()) if n > max(limit, debt.get(k, 0))]


def test_no_function_over_60_lines_past_its_listed_size():
    functions, _ = _sizes()
    over = _over(functions, MAX_FUNCTION_LINES, FUNCTION_DEBT)
    assert not over, f"over {MAX_FUNCTION_LINES} lines (split it):\n" + "\n".join(over)


def test_no_file_over_500_lines_past_its_listed_size():
    _, files = _sizes()
    over = _over(files, MAX_FILE_LINES, FILE_DEBT)
    assert not over, f"over {MAX_FILE_LINES} lines (split it):\n" + "\n".join(over)
