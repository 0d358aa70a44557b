"""The logic of tools/vm-run: run a command where vcan0 exists, in a VM if need be."""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
import time
from pathlib import Path

from hilrig.bus import has_socketcan

PROJECT = Path(__file__).resolve().parent.parent
MARK = "HILRIG_VM_EXIT="
KERNEL_LINE = re.compile(r"^\[\s*\d+\.\d+\]")


def run_here(cmd: list[str]) -> int:
    subprocess.run([str(PROJECT / ".venv/bin/hilrig"), "vcan"], check=True)
    return subprocess.call(cmd)


def run_in_vm(cmd: list[str]) -> int:
    t0 = time.monotonic()
    setup = subprocess.run([str(PROJECT / "tools/vm-setup")], capture_output=True, text=True, check=False)
    if setup.returncode != 0:
        sys.stderr.write(setup.stderr)
        print("vm-run: VM set-up failed", file=sys.stderr)
        return 125
    kernel = setup.stdout.strip().splitlines()[-1]
    # Python in the VM reads the project over 9p under emulation: compiling every module
    # there at each start took minutes. Byte-compile here once, and let the VM use it.
    subprocess.run(
        [
            sys.executable,
            "-m",
            "compileall",
            "-q",
            "-j",
            "0",
            str(PROJECT / ".venv/lib"),
            str(PROJECT / "hilrig"),
            str(PROJECT / "firmware_model"),
            str(PROJECT / "tests"),
        ],
        check=False,
        stdout=subprocess.DEVNULL,
        env={**os.environ, "PYTHONDONTWRITEBYTECODE": ""},
    )
    t_setup = time.monotonic() - t0
    env_pass = " ".join(f"{k}={shlex.quote(v)}" for k, v in os.environ.items() if k in ("CI", "HILRIG_REQUIRE_VCAN"))
    inner = (
        f"cd {shlex.quote(str(PROJECT))} && export PATH={shlex.quote(str(PROJECT / '.venv/bin'))}:$PATH"
        f" HILRIG_IN_VM=1 {env_pass} && unset PYTHONDONTWRITEBYTECODE"
        " && .venv/bin/hilrig vcan && ip link show vcan0 >/dev/null"
        f" && {{ {shlex.join(cmd)}; }}; echo {MARK}$?"
    )
    vng = [
        str(PROJECT / ".venv/bin/vng"),
        "--run",
        kernel,
        "--disable-kvm",
        "--memory",
        "2G",
        "--cpus",
        "2",
        "--verbose",
        "--exec",
        inner,
    ]
    env = {**os.environ, "PATH": f"{PROJECT / '.venv/bin'}:{os.environ.get('PATH', '')}"}
    code: int | None = None
    t_boot = time.monotonic()
    with subprocess.Popen(vng, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env) as p:
        assert p.stdout is not None
        for line in p.stdout:
            if line.startswith(MARK):
                code = int(line[len(MARK) :].strip() or 125)
            elif not KERNEL_LINE.match(line):
                sys.stdout.write(line)
                sys.stdout.flush()
    t_end = time.monotonic()
    print(f"vm-run: set-up {t_setup:.1f} s, VM boot and command {t_end - t_boot:.1f} s", file=sys.stderr)
    if code is None:
        print("vm-run: the VM ended without the command's exit code (did it boot?)", file=sys.stderr)
        return 125
    return code


def main() -> int:
    cmd = sys.argv[1:]
    if not cmd:
        print("usage: tools/vm-run CMD [ARGS...]", file=sys.stderr)
        return 2
    if has_socketcan():
        return run_here(cmd)
    return run_in_vm(cmd)


if __name__ == "__main__":
    sys.exit(main())
