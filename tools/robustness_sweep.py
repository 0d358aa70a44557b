"""Robustness of the working default: k1..k5 moved by +-20 %, gyro noise, one extra sample of delay.

Prints a markdown table and writes it, with the raw numbers, to docs/generated/.
    .venv/bin/python tools/robustness_sweep.py [--controllers enhanced_mfac baseline_mfac ...]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from hilrig.model.dynamics import PlantConfig
from hilrig.offline.experiments import run_case
from hilrig.paths import PROJECT_DIR

GYRO_NOISE_STD = 0.1  # deg/s, a typical MEMS gyro at 100 Hz
LIMIT_FACTOR = 3.0


def cases() -> list[tuple[str, dict[str, Any]]]:
    nominal = PlantConfig()
    out: list[tuple[str, dict[str, Any]]] = [("nominal", {})]
    for k in ("k1", "k2", "k3", "k4", "k5"):
        for f in (0.8, 1.2):
            out.append((f"{k} x{f}", {"plant": {**nominal.model_dump(), k: getattr(nominal, k) * f}}))
    out.append((f"gyro noise {GYRO_NOISE_STD} deg/s", {"sensors": {"gyro": {"noise_std": GYRO_NOISE_STD, "seed": 1}}}))
    out.append(("+1 sample delay", {"servo": {"delay_samples": 1}}))
    return out


def sweep(controller: str) -> dict[str, float]:
    return {name: run_case(controller, scenario_overrides=ov)["rmse_after_10s_deg"] for name, ov in cases()}


def worst_ratio(results: dict[str, float]) -> float:
    return max(results.values()) / results["nominal"]


def table(results: dict[str, dict[str, float]]) -> str:
    controllers = list(results)
    lines = ["| case | " + " | ".join(controllers) + " |", "|---|" + "---|" * len(controllers)]
    for n, _ in cases():
        cells = [f"{results[c][n]:.4f} ({results[c][n] / results[c]['nominal']:.2f}x)" for c in controllers]
        lines.append(f"| {n} | " + " | ".join(cells) + " |")
    lines.append(
        "| **worst / nominal** | " + " | ".join(f"**{worst_ratio(results[c]):.2f}x**" for c in controllers) + " |"
    )
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--controllers", nargs="+", default=["enhanced_mfac", "baseline_mfac", "cfdl_mfac", "pid"])
    ap.add_argument("--out", default=str(PROJECT_DIR / "docs" / "generated"))
    args = ap.parse_args()
    results = {c: sweep(c) for c in args.controllers}
    worst = {c: worst_ratio(r) for c, r in results.items()}
    text = table(results)
    print("RMS yaw error after 10 s, deg (ratio to the controller's own nominal):\n")
    print(text)
    verdict = {c: worst[c] <= LIMIT_FACTOR for c in args.controllers}
    print(f"\nwithin {LIMIT_FACTOR:g}x of nominal in every case: {verdict}")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "robustness.md").write_text(text + "\n")
    (out / "robustness.json").write_text(json.dumps(results, indent=2) + "\n")


if __name__ == "__main__":
    main()
