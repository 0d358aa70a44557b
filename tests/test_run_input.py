"""`hilrig run` on input a new user gives it: a short run, and a run of no steps."""

import json
import xml.etree.ElementTree as ET

from helpers import PAPER, run_hilrig, run_rig


def test_a_run_shorter_than_10_s_reports_tracking_as_not_applicable_not_as_a_failure(tmp_path, udp_bus):
    junit = tmp_path / "junit.xml"
    r = run_rig(PAPER, "lockstep", udp_bus, tmp_path / "run", "--duration", "2", "--no-monitor", "--junit", str(junit))
    assert r.returncode == 0, r.stdout + r.stderr
    m = json.loads((tmp_path / "run" / "metrics.json").read_text())
    tracking = {c["name"]: c for c in m["checks"]}["tracking"]
    assert tracking["verdict"] == "not_applicable" and "before 10 s" in tracking["detail"]
    assert m["passed"] is True
    assert "[N/A] tracking" in r.stdout
    suite = ET.parse(junit).getroot().find("testsuite")
    assert suite is not None and suite.get("skipped") == "1" and suite.get("failures") == "0"


def test_a_run_of_no_steps_is_refused_with_the_fix(tmp_path):
    r = run_hilrig("run", str(PAPER), "--duration", "0", "--out", str(tmp_path / "run"), timeout=60)
    assert r.returncode == 2
    assert "--duration 0 is shorter than one sample (0.01 s)" in r.stderr
    assert "Traceback" not in r.stderr
    assert not (tmp_path / "run").exists(), "nothing was started"
