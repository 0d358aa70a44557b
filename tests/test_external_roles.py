"""The roles are the real rig's: hilrig drives a platform it did not write, and tests a controller it did not write.

The stand-ins (tests/standins/) are bare python-can scripts that import nothing from
hilrig: they know the DBC and nothing else. If the controller needed anything more from
the platform than its sensor frames, or the emulator anything more from the controller
than its commands and heartbeat, these runs would fail.
"""

from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest
from helpers import (
    STANDINS,
    arming_log,
    bus_kwargs,
    check_responses_against_log,
    run_rig,
    short_scenario,
    start_standin,
)

from hilrig.observe.trace import Trace
from hilrig.protocol import DBC_PATH

pytestmark = pytest.mark.serial  # a real-time run: alone on the machine (tools/test)


def test_the_standins_import_nothing_from_hilrig():
    scripts = sorted(STANDINS.glob("*.py"))
    assert [s.name for s in scripts] == ["outside_controller.py", "outside_platform.py"]
    for script in scripts:
        imports = [x.split()[1] for x in script.read_text().splitlines() if x.startswith(("import ", "from "))]
        assert not [i for i in imports if i.split(".")[0] == "hilrig"], script
        assert set(imports) <= {"json", "sys", "time", "can", "cantools", "e2e.p01"}, imports


def drive_outside_platform(
    tmp_path, udp_bus, *platform_args: str, seconds: float = 4.0
) -> subprocess.CompletedProcess[str]:
    """A real-time run of *seconds* of hilrig driving the outside-platform stand-in (given *platform_args*)."""
    sc = short_scenario(tmp_path, acceptance={"max_rmse_after_10s_deg": None}, timing={"max_deadline_misses": 10**6})
    platform = start_standin("outside_platform", bus_kwargs(udp_bus), str(DBC_PATH), "60", *platform_args)
    try:
        return run_rig(
            sc, "realtime", udp_bus, tmp_path / "run", "--plant", "external", "--duration", str(seconds), timeout=120
        )
    finally:
        platform.kill()
        platform.wait()


def test_controller_and_conductor_drive_an_outside_platform(tmp_path, udp_bus):
    r = drive_outside_platform(tmp_path, udp_bus)
    assert r.returncode == 0, r.stdout + r.stderr
    m = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert m["roles"] == {"plant": "external", "controller": "internal"}
    assert m["plant"]["outcome"] == "external"
    assert m["timing"]["cycles"] == 400
    assert m["tracking"]["error_source"] == "sensor", "an outside platform's truth is unknown"
    (failsafe,) = [c for c in m["checks"] if c["name"] == "platform_failsafe"]
    assert failsafe["verdict"] == "pass" and " ServoFeedback frames" in failsafe["detail"], failsafe
    # With no emulator to time the loop, the conductor times it on the bus: the deadline
    # verdict stands on an outside platform too.
    assert m["timing"]["platform_deadline_misses"] is None
    responses = m["conductor"]["responses"]
    assert responses["judged"] + responses["sensor_late"] == 400
    assert m["timing"]["response_us"]["count"] == responses["judged"] - sum(
        x["latency_s"] is None for x in responses["misses"]
    )
    # Timed on the conductor's socket, as the logger's frame log times it: the frames'
    # receive stamps, not when a busy host let the conductor read them.
    check_responses_against_log(tmp_path / "run", m)
    assert m["timing"]["deadline_misses"] == responses["deadline_misses"]
    trace = Trace.read_csv(tmp_path / "run" / "trace.csv")
    assert len(trace) == 400
    assert np.all(np.isfinite(trace["ref_angle"])), "every step had its reference"
    err = trace["angle"] - trace["ref_angle"]
    # The platform starts 5 deg off the reference; the controller pulls it in within a
    # second or two. Untracked (the servo held at trim), the error stays near 5 deg.
    late = trace["t"] >= 3.0
    assert np.sqrt(np.mean(err[late] ** 2)) < 0.5, f"RMS over the last second {np.sqrt(np.mean(err[late] ** 2)):.3f}"


def test_the_emulator_and_conductor_test_an_outside_controller(tmp_path, udp_bus):
    sc = short_scenario(tmp_path, acceptance={"max_rmse_after_10s_deg": None})
    controller = start_standin("outside_controller", bus_kwargs(udp_bus), str(DBC_PATH))
    try:
        r = run_rig(sc, "lockstep", udp_bus, tmp_path / "run", "--controller-node", "external", "--duration", "8")
        controller.wait(timeout=30)  # it stops on the conductor's STOP
    finally:
        if controller.poll() is None:
            controller.kill()
            controller.wait()
    assert r.returncode == 0, r.stdout + r.stderr
    m = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert m["roles"] == {"plant": "emulator", "controller": "external"}
    assert m["timing"]["cycles"] == 800
    trace = Trace.read_csv(tmp_path / "run" / "trace.csv")
    # The emulator applied the stand-in's commands (a PID around trim), not hilrig's MFAC.
    assert np.all(np.isfinite(trace["command"]))
    assert np.all(np.isnan(trace["ppd"])), "no hilrig controller ran"
    err = trace["true_angle"] - trace["ref_angle"]
    assert np.sqrt(np.mean(err[trace["t"] >= 6.0] ** 2)) < 1.0


def test_an_outside_platform_that_goes_to_failsafe_unasked_fails_the_run(tmp_path, udp_bus):
    # Its status says FAILSAFE from 2.5 s on, with no fault scheduled and no E-stop: the
    # conductor reads it from ServoFeedback (the binding's servo_status) and fails the run.
    r = drive_outside_platform(tmp_path, udp_bus, "2.5")
    assert r.returncode == 1, r.stdout + r.stderr
    m = json.loads((tmp_path / "run" / "metrics.json").read_text())
    (check,) = [c for c in m["checks"] if c["name"] == "platform_failsafe"]
    assert check["verdict"] == "fail", check
    at = float(check["detail"].split("unasked at ")[1].split(" s")[0])
    assert 2.3 <= at <= 2.7, check  # the run's clock starts at its first step, near the platform's own
    assert m["conductor"]["platform_status"]["failsafe_spans"][-1][1] is None  # still in failsafe at the end
    assert [c["verdict"] for c in m["checks"] if c["name"] == "run_completed"] == ["pass"]


def test_a_platform_armed_after_the_controller_is_not_taken_for_a_servo_fault(tmp_path, udp_bus):
    # Its status says FAILSAFE, the servo held at trim, for the first second of commands: a
    # platform armed by its own switch after the controller (hilrig's emulator arms on START,
    # after ARM). A servo in failsafe follows no command: the controller's guard does not
    # judge it then, and judges it afresh once it follows. (Judged, it latched at 0.5 s.)
    r = drive_outside_platform(tmp_path, udp_bus, "inf", "1.0", seconds=5.0)
    m = json.loads((tmp_path / "run" / "metrics.json").read_text())
    failed = {c["name"]: c["detail"] for c in m["checks"] if c["verdict"] == "fail"}
    assert list(failed) == ["platform_failsafe"], r.stdout + r.stderr  # the platform's, not the controller's
    assert r.returncode == 1
    c = json.loads((tmp_path / "run" / "controller.json").read_text())
    # The law held while the servo followed nothing (it would learn from a plant that does not
    # answer), and released once it did.
    assert [(g["state"], g["cause"]) for g in c["guard"]] == [("hold", "released"), ("ok", None)], c["guard"]
    assert 0.9 <= (c["guard"][1]["t"] - c["guard"][0]["t"]) <= 1.2, c["guard"]
    assert "failsafe" not in [state for state, _ in arming_log(c)], arming_log(c)
    trace = Trace.read_csv(tmp_path / "run" / "trace.csv")
    # As test_controller_and_conductor_drive_an_outside_platform judges it, 1 s later: 3 s after
    # the servo first follows. (With the law stepped through that second, RMS 33 deg.)
    err = (trace["angle"] - trace["ref_angle"])[trace["t"] >= 4.0]
    assert np.sqrt(np.mean(err**2)) < 0.5, "the servo followed once armed, and the controller pulled the platform in"
