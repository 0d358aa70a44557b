"""The vcan group: the rig on real SocketCAN, checked by can-utils. Run by tools/test,
directly where vcan0 is up, otherwise inside a VM (tools/vm-run).

Where vcan0 cannot be had, the group skips with the reason, except in CI or with
HILRIG_REQUIRE_VCAN=1, where it fails: CI never skips it silently.
"""

import os
import shutil

import pytest

from hilrig.bus import interface_up


@pytest.fixture(scope="session")
def vcan0():
    missing = []
    if not interface_up("vcan0"):
        missing.append("vcan0 is not up (tools/vm-run brings it up in a VM; `sudo hilrig vcan` on a host with vcan)")
    for tool in ("candump", "canplayer"):
        if shutil.which(tool) is None:
            missing.append(f"{tool} not found (apt-get install can-utils)")
    if missing:
        why = "vcan group cannot run: " + "; ".join(missing)
        if os.environ.get("CI") == "true" or os.environ.get("HILRIG_REQUIRE_VCAN") == "1":
            pytest.fail(why)
        pytest.skip(why)
    return "vcan0"


#: What the group measured, printed at the end of the run so that the CI log shows it.
FINDINGS = pytest.StashKey[list[str]]()


@pytest.fixture(scope="session")
def findings(request):
    return request.config.stash.setdefault(FINDINGS, [])


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    lines = config.stash.get(FINDINGS, [])
    if lines:
        terminalreporter.section("vcan group: what was on the wire")
        for line in lines:
            terminalreporter.write_line(line)
