"""tools/vm-run: the command runs where vcan0 exists, and its exit code and output come back.

CI's verdict on the vcan group rests on this exit code (virtme-ng does not pass it on, so
tools/vm-run carries it out on a marker line): a route that returned 0 whatever happened
would make a failing group look green.
"""

import subprocess

import pytest

from hilrig.bus import has_socketcan
from hilrig.paths import PROJECT_DIR

pytestmark = pytest.mark.skipif(
    has_socketcan(), reason="this kernel has SocketCAN: tools/vm-run runs commands here, not in a VM"
)


def test_vm_run_returns_the_commands_exit_code_and_output_with_vcan0_up():
    probe = "ip -details link show vcan0 | grep -q 'vcan ' && echo vcan0-is-up-inside; exit 7"
    r = subprocess.run(
        [str(PROJECT_DIR / "tools/vm-run"), "sh", "-c", probe], capture_output=True, text=True, timeout=600
    )
    assert r.returncode == 7, r.stdout[-2000:] + r.stderr[-2000:]
    assert "vcan0-is-up-inside" in r.stdout
    assert "HILRIG_VM_EXIT" not in r.stdout  # the marker line is consumed, not shown
