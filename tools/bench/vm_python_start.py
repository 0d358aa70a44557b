"""Benchmark: how long Python takes to start inside tools/vm-run's VM, with and without the images.

Inside the VM (qemu without KVM), each hilrig node is a Python process, and its start-up
dominated the vcan group's time. tools/vm-run gives the guest the virtualenv and the
interpreter as read-only ext4 images on virtio disks; HILRIG_VM_IMAGES=0 reads them over
the guest's 9p root instead, as before. Both VMs are booted in the same run; each import
is timed REPEAT times in a fresh process and the median is reported, with the ratio.

    .venv/bin/python tools/bench/vm_python_start.py [--repeat 3]
Writes docs/generated/bench_vm_python_start.json.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys

from hilrig.paths import PROJECT_DIR

PROBES = {
    "python -c pass": "pass",
    "import numpy": "import numpy",
    "import can": "import can",
    "import cantools": "import cantools",
    "import scipy.signal": "import scipy.signal",
    "hilrig plant --help": None,
}
MARK = "BENCH "


def guest_script(repeat: int) -> str:
    """Runs in the guest: times each probe in fresh processes and prints one marked line per run."""
    lines = []
    for name, code in PROBES.items():
        argv = f".venv/bin/python -c '{code}'" if code else ".venv/bin/python -m hilrig plant --help"
        lines.append(
            f"for i in $(seq {repeat}); do s=$(date +%s.%N); {argv} >/dev/null 2>&1;"
            f' e=$(date +%s.%N); echo "{MARK}{name}|$s|$e"; done'
        )
    return "\n".join(lines)


def run_vm(images: bool, repeat: int) -> dict[str, float]:
    env = {**os.environ, "HILRIG_VM_IMAGES": "1" if images else "0"}
    r = subprocess.run(
        [str(PROJECT_DIR / "tools/vm-run"), "sh", "-c", guest_script(repeat)],
        capture_output=True,
        text=True,
        env=env,
        timeout=3600,
    )
    if r.returncode != 0:
        sys.exit(f"vm_python_start: the VM run failed ({r.returncode}):\n{r.stdout[-2000:]}{r.stderr[-2000:]}")
    times: dict[str, list[float]] = {}
    for line in r.stdout.splitlines():
        if line.startswith(MARK):
            name, start, end = line[len(MARK) :].split("|")
            times.setdefault(name, []).append(float(end) - float(start))
    return {name: statistics.median(v) for name, v in times.items()}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    over_9p = run_vm(images=False, repeat=args.repeat)
    from_images = run_vm(images=True, repeat=args.repeat)
    rows = {
        name: {"9p_s": over_9p[name], "images_s": from_images[name], "speedup": over_9p[name] / from_images[name]}
        for name in PROBES
    }
    print(f"Python start inside the VM, median of {args.repeat} fresh processes each:")
    print(f"  {'':24} {'over 9p':>9} {'images':>9} {'speed-up':>9}")
    for name, row in rows.items():
        print(f"  {name:24} {row['9p_s']:8.2f}s {row['images_s']:8.2f}s {row['speedup']:8.1f}x")
    out = PROJECT_DIR / "docs/generated/bench_vm_python_start.json"
    out.write_text(json.dumps({"repeat": args.repeat, "probes": rows}, indent=2) + "\n")
    print(f"written to {out.relative_to(PROJECT_DIR)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
