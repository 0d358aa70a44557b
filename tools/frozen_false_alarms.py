#!/usr/bin/env python3
"""False alarms of the guard's detectors, the frozen sensor and the servo, where nothing is broken.

    .venv/bin/python tools/frozen_false_alarms.py [--draws N] [--workers 2]

Runs the paper scenario, the platform at rest, and the first N draws of the robustness
campaign (its plant, gyro noise and bias, servo delay and disturbance ranges) for each of
its controllers, offline, behind the guard, and counts the periods each detector flagged
(firmware_model/frozen.py, firmware_model/servo_check.py). Prints the table and writes
docs/generated/frozen_false_alarms.json.
"""

from __future__ import annotations

import argparse
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from firmware_model import Controller  # noqa: E402
from firmware_model.failsafe import Cause, InputGuard  # noqa: E402
from hilrig.campaign.runner import Job, build_case, campaign_jobs  # noqa: E402
from hilrig.campaign.spec import load_campaign  # noqa: E402
from hilrig.offline.simulation import simulate  # noqa: E402
from hilrig.paths import CONFIG_DIR  # noqa: E402
from hilrig.scenario import Scenario, build_controller, load_scenario  # noqa: E402

OUT = ROOT / "docs" / "generated" / "frozen_false_alarms.json"
DETECTORS = (Cause.FROZEN, Cause.SERVO)


def flagged(sc: Scenario, controller: Controller) -> dict[str, int]:
    """The periods each detector flagged over one offline run of *sc*."""
    counts: dict[str, int] = {}

    def read(guard: InputGuard) -> None:
        counts.update({c.value: guard.bad_by_cause[c] for c in DETECTORS})

    simulate(sc, controller, on_guard=read)
    return counts


def run_job(job: Job) -> dict[str, int]:
    return flagged(*build_case(job))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--draws", type=int, default=256)
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args()
    paper = load_scenario("paper_fig4")
    still = paper.reference.model_copy(update={"initial": paper.plant.phi0, "steps": [], "start": paper.plant.phi0})
    rest = paper.model_copy(update={"reference": still, "disturbance": []})
    campaign = load_campaign(CONFIG_DIR / "campaigns" / "robustness.yaml")
    jobs = [j for j in campaign_jobs(campaign) if j.case.index < a.draws * len(campaign.controllers)]
    with ProcessPoolExecutor(a.workers) as pool:
        rows = list(pool.map(run_job, jobs, chunksize=8))
    groups = {
        "paper scenario": [flagged(paper, build_controller(paper))],
        "at rest": [flagged(rest, build_controller(rest))],
        f"robustness campaign, {a.draws} draws x {len(campaign.controllers)} controllers": rows,
    }
    figures = {
        name: {
            "cases": len(g),
            **{f"{c.value}_periods": sum(r[c.value] for r in g) for c in DETECTORS},
            **{f"{c.value}_cases": sum(r[c.value] > 0 for r in g) for c in DETECTORS},
        }
        for name, g in groups.items()
    }
    for name, f in figures.items():
        print(
            f"{name}: {f['cases']} cases; frozen flagged in {f['frozen_cases']} ({f['frozen_periods']} periods),"
            f" servo in {f['servo_cases']} ({f['servo_periods']} periods)"
        )
    OUT.write_text(json.dumps(figures, indent=2) + "\n")
    print(f"written to {OUT.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
