"""Generated docs are what their generators produce now: the paper-reproduction tables and the architecture doc."""

import subprocess
import sys

import pytest

from hilrig.paths import PROJECT_DIR


@pytest.mark.parametrize(
    ("tool", "timeout"),
    [("paper_tables.py", 300), ("architecture.py", 60)],
)
def test_generated_doc_is_current(tool, timeout):
    r = subprocess.run(
        [sys.executable, str(PROJECT_DIR / "tools" / tool), "--check"],
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    assert r.returncode == 0, r.stderr + f"\nregenerate with: .venv/bin/python tools/{tool}"
