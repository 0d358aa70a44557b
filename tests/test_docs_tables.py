"""docs/paper-reproduction.md's tables are what tools/paper_tables.py produces now."""

import subprocess
import sys

from hilrig.paths import PROJECT_DIR


def test_paper_reproduction_tables_are_current():
    r = subprocess.run(
        [sys.executable, str(PROJECT_DIR / "tools" / "paper_tables.py"), "--check"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr + "\nregenerate with: .venv/bin/python tools/paper_tables.py"


def test_architecture_doc_is_what_the_dbc_says():
    r = subprocess.run(
        [sys.executable, str(PROJECT_DIR / "tools" / "architecture.py"), "--check"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 0, r.stderr + "\nregenerate with: .venv/bin/python tools/architecture.py"
