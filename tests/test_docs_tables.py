"""Generated docs are what their generators produce now: the paper tables, the architecture doc, the fault matrix.

The fault matrix comes from real lockstep rig runs, one per scenario of configs/scenarios/faults/;
its check also fails when any of those runs does not pass.
"""

import subprocess
import sys

import pytest

from hilrig.paths import PROJECT_DIR


@pytest.mark.parametrize(
    ("tool", "timeout"),
    [
        ("paper_tables.py", 300),
        ("architecture.py", 60),
        # 30 lockstep runs: 2.5 min on an idle machine; past the suite's 300 s under load.
        pytest.param("fault_matrix.py", 900, marks=pytest.mark.timeout(960)),
    ],
)
def test_generated_doc_is_current(tool, timeout):
    r = subprocess.run(
        [sys.executable, str(PROJECT_DIR / "tools" / tool), "--check"],
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    assert r.returncode == 0, r.stderr + f"\nregenerate with: .venv/bin/python tools/{tool}"
