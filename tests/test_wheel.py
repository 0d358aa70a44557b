"""A wheel installed outside the checkout finds its bundled configs and runs the paper scenario by name."""

from __future__ import annotations

import json
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

from hilrig.paths import PROJECT_DIR

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> Path:
    """A fresh venv with hilrig's wheel in it; the test venv's packages serve as its dependencies (--no-deps)."""
    d = tmp_path_factory.mktemp("wheel")
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", str(d / "dist"), str(PROJECT_DIR)],
        check=True,
        timeout=600,
    )
    wheel = next((d / "dist").glob("hilrig-*.whl"))
    venv = d / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    py = venv / "bin" / "python"
    site = subprocess.run(
        [str(py), "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    (Path(site) / "test_venv_packages.pth").write_text(sysconfig.get_path("purelib") + "\n")
    subprocess.run([str(py), "-m", "pip", "install", "-q", "--no-deps", str(wheel)], check=True, timeout=600)
    return venv


def test_the_installed_package_is_the_wheel_not_the_checkout(installed, tmp_path):
    r = subprocess.run(
        [str(installed / "bin" / "python"), "-c", "import hilrig.paths as p; print(p.CONFIG_DIR)"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        check=True,
    )
    config_dir = Path(r.stdout.strip())
    assert installed in config_dir.parents, config_dir
    assert (config_dir / "scenarios" / "paper_fig4.yaml").is_file()


def test_sim_and_run_find_the_paper_scenario_by_name_from_an_empty_directory(installed, tmp_path, udp_bus):
    empty = tmp_path / "empty"
    empty.mkdir()
    hilrig = str(installed / "bin" / "hilrig")
    sim = subprocess.run([hilrig, "sim", "paper_fig4", "--no-figure"], capture_output=True, text=True, cwd=empty)
    assert sim.returncode == 0, sim.stderr
    assert "paper_fig4 with enhanced_mfac, 6000 steps" in sim.stdout
    run = subprocess.run(
        [hilrig, "run", "paper_fig4", "--duration", "2", "--bus", str(udp_bus), "--quiet", "--no-monitor"],
        capture_output=True,
        text=True,
        cwd=empty,
        timeout=300,
    )
    assert run.returncode == 0, run.stdout + run.stderr
    m = json.loads((empty / "runs" / "paper_fig4-lockstep" / "metrics.json").read_text())
    assert m["timing"]["cycles"] == 200 and m["passed"] is True
    assert m["provenance"]["packages"]["hilrig"] == "0.1.0"
