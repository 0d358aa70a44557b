"""`hilrig sim` as a user runs it: a real subprocess, real files."""

import json
import subprocess
import sys

from hilrig.observe.trace import Trace
from hilrig.paths import CONFIG_DIR


def hilrig(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "hilrig", *args], capture_output=True, text=True, cwd=cwd, timeout=120)


def test_sim_writes_metrics_trace_and_figure(tmp_path):
    out = tmp_path / "run"
    r = hilrig("sim", str(CONFIG_DIR / "scenarios" / "paper_fig4.yaml"), "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert "yaw RMS error after 10 s" in r.stdout
    m = json.loads((out / "metrics.json").read_text())
    for key in ("rmse_deg", "rmse_after_10s_deg", "max_abs_error_after_10s_deg"):
        assert isinstance(m["tracking"][key], float)
    assert m["tracking"]["rmse_after_10s_deg"] <= 0.05
    trace = Trace.read_csv(out / "trace.csv")
    assert len(trace) == 6000
    assert (out / "figure.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "controller:" in (out / "config.yaml").read_text()


def test_sim_with_a_bad_controller_name_says_what_exists(tmp_path):
    r = hilrig("sim", str(CONFIG_DIR / "scenarios" / "paper_fig4.yaml"), "--controller", "lqr", "--out", str(tmp_path))
    assert r.returncode == 2
    assert "controller 'lqr' not found" in r.stderr and "enhanced_mfac" in r.stderr
    assert "Traceback" not in r.stderr


def test_sim_with_a_bad_scenario_names_the_key(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("duration: -5\n")
    r = hilrig("sim", str(bad), "--out", str(tmp_path / "o"))
    assert r.returncode == 2
    assert f"{bad}: key 'duration': Input should be greater than 0" in r.stderr
