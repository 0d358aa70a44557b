"""The logic of tools/vm-run: run a command where vcan0 exists, in a VM if need be."""

from __future__ import annotations

import hashlib
import json
import os
import platform
import re
import shlex
import shutil
import signal
import subprocess
import sys
import sysconfig
import time
from dataclasses import dataclass
from pathlib import Path

from hilrig.bus import has_socketcan

PROJECT = Path(__file__).resolve().parent.parent
MARK = "HILRIG_VM_EXIT="
KERNEL_LINE = re.compile(r"^\[\s*\d+\.\d+\]")


@dataclass(frozen=True)
class Image:
    """Host files and directories in a read-only ext4 image, each mounted over its own path in the guest.

    Python reads hundreds of small files at each start, and maps its shared library; over
    the guest's 9p root, under emulation, that took 10-50 s per process. From a virtio
    disk the guest's page cache keeps them.
    """

    serial: str  # the virtio disk's serial, which names it in the guest's /sys/block/*/serial
    entries: tuple[Path, ...]
    key: str  # the image is rebuilt when this changes
    skip: tuple[Path, ...] = ()  # directories left out of it (the guest sees them over 9p)

    def build(self, cache: Path) -> Path:
        img, stamp, stage = (cache / f"{self.serial}{ext}" for ext in (".ext4", ".key", ".stage"))
        if img.exists() and stamp.exists() and stamp.read_text() == self.key:
            return img
        shutil.rmtree(stage, ignore_errors=True)
        stage.mkdir(parents=True)
        size = 0
        for i, src in enumerate(self.entries):
            size += _stage(src, stage / str(i), self.skip)
        img.unlink(missing_ok=True)
        with img.open("wb") as f:
            f.truncate(int(size * 1.3) + (64 << 20))  # sparse; room for ext4's own blocks
        mke2fs = ["mke2fs", "-q", "-t", "ext4", "-O", "^has_journal", "-E", "root_owner=0:0", "-d", str(stage)]
        subprocess.run([*mke2fs, str(img)], check=True)
        shutil.rmtree(stage)
        stamp.write_text(self.key)
        return img

    def mount_script(self) -> str:
        """Shell for the guest: find the disk by its serial, mount it, bind each entry over its path."""
        mnt = f"/run/hilrig/{self.serial}"
        binds = " && ".join(f"mount --bind {mnt}/{i} {shlex.quote(str(src))}" for i, src in enumerate(self.entries))
        return (
            f"dev=; for b in /sys/block/vd*; do"
            f' [ "$(cat $b/serial 2>/dev/null)" = {self.serial} ] && dev=/dev/${{b##*/}}; done;'
            f' if [ -n "$dev" ] && mkdir -p {mnt} && mount -o ro -t ext4 $dev {mnt} && {binds};'
            f" then :; else echo 'vm-run: warning: the {self.serial} image is not mounted;"
            f" Python reads its files over 9p (slow)' >&2; fi"
        )


def _stage(src: Path, dst: Path, skip: tuple[Path, ...]) -> int:
    """Hard-link (or copy, across file systems) *src* to *dst*, leaving out *skip*; returns the bytes."""

    def place(a: str, b: str) -> None:
        try:
            os.link(a, b)
        except OSError:
            shutil.copy2(a, b)

    if src.is_file():
        place(str(src), str(dst))
        return src.stat().st_size
    skipped = {p.resolve() for p in skip}
    shutil.copytree(
        src,
        dst,
        symlinks=True,
        copy_function=place,
        ignore=lambda d, names: [n for n in names if (Path(d) / n).resolve() in skipped],
    )
    return sum(f.stat().st_size for f in dst.rglob("*") if f.is_file() and not f.is_symlink())


def python_images() -> list[Image]:
    """The virtualenv, and the interpreter with its standard library, each keyed by what is installed."""
    venv = PROJECT / ".venv"
    site = Path(sysconfig.get_paths()["purelib"])
    installed = sorted(p.name for p in site.glob("*.dist-info"))
    stamp = venv / ".hilrig-installed"  # tools/setup-env touches it after each install
    when = str(stamp.stat().st_mtime_ns) if stamp.exists() else ""
    venv_key = hashlib.sha256("\n".join([sys.version, when, *installed, (venv / "pyvenv.cfg").read_text()]).encode())
    stdlib = Path(sysconfig.get_paths()["stdlib"])
    interpreter = [Path(getattr(sys, "_base_executable", sys.executable)).resolve(), stdlib]
    libdir, soname = sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("INSTSONAME")
    if sysconfig.get_config_var("Py_ENABLE_SHARED") and libdir and soname and (Path(libdir) / soname).is_file():
        interpreter.append(Path(libdir) / soname)
    # Not the interpreter's own site-packages (the venv does not use it) nor its test suite.
    skip = (stdlib / "site-packages", stdlib / "dist-packages", stdlib / "test")
    return [
        Image("hilrig_venv", (venv,), venv_key.hexdigest()),
        Image("hilrig_python", tuple(interpreter), hashlib.sha256(sys.version.encode()).hexdigest(), skip),
    ]


#: A KVM guest of vng boots and answers in 1-5 s; TCG here takes about 25 s. A guest that
#: has not answered in this time hangs (as KVM guests do on these hosts).
KVM_PROBE_TIMEOUT_S = 15.0
KVM_OK = "HILRIG_KVM_OK"
KVM_VERDICT = PROJECT / ".cache/vm/kvm-verdict.json"


@dataclass(frozen=True)
class Accel:
    """How the guest runs: "kvm" or "tcg", and why."""

    kind: str
    reason: str


def host_key() -> str:
    """What a cached KVM verdict holds for: this host's kernel and machine."""
    return f"{platform.node()} {platform.release()} {platform.machine()}"


@dataclass(frozen=True)
class Probe:
    answered: bool
    detail: str  # how it ended, for the log


def probe_guest(cmd: list[str], timeout: float, env: dict[str, str] | None = None) -> Probe:
    """Run a probe guest: it answers when it prints KVM_OK before *timeout*. A hung one is killed, children too."""
    t0 = time.monotonic()
    with subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True, env=env
    ) as p:
        try:
            out, _ = p.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.communicate()
            return Probe(False, f"a probe guest under KVM did not answer within {timeout:g} s (it hangs on this host)")
    took = time.monotonic() - t0
    if KVM_OK in out:
        return Probe(True, f"a probe guest answered under KVM in {took:.1f} s")
    last = out.strip().splitlines()[-1] if out.strip() else ""
    return Probe(False, f"a probe guest under KVM exited ({p.returncode}) without answering: {last[:200]}")


def choose_accel(
    probe_cmd: list[str],
    kvm: Path = Path("/dev/kvm"),
    verdict_file: Path = KVM_VERDICT,
    timeout: float = KVM_PROBE_TIMEOUT_S,
    env: dict[str, str] | None = None,
) -> Accel:
    """KVM when /dev/kvm is usable and a trivial guest answers under it, else TCG (software emulation).

    The probe's verdict is cached for this host, so a host where KVM guests hang pays
    the probe's timeout once, not at every run.
    """
    if not kvm.exists():
        return Accel("tcg", f"no {kvm}")
    if not os.access(kvm, os.R_OK | os.W_OK):
        return Accel("tcg", f"{kvm} is there but this user cannot open it (a udev rule gives access)")
    key = host_key()
    try:
        cached = json.loads(verdict_file.read_text())
        if cached.get("host") == key:
            return Accel(cached["kind"], f"cached verdict for this host ({cached['when']}): {cached['reason']}")
    except (OSError, ValueError, KeyError):
        pass
    probe = probe_guest(probe_cmd, timeout, env)
    accel = Accel("kvm" if probe.answered else "tcg", probe.detail)
    verdict_file.parent.mkdir(parents=True, exist_ok=True)
    verdict_file.write_text(
        json.dumps({"host": key, "kind": accel.kind, "reason": accel.reason, "when": time.strftime("%Y-%m-%d %H:%M")})
    )
    return accel


def vm_env() -> dict[str, str]:
    """vng runs virtme-run and friends from the virtualenv: its bin first on PATH."""
    return {**os.environ, "PATH": f"{PROJECT / '.venv/bin'}:{os.environ.get('PATH', '')}"}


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
    vng_bin = str(PROJECT / ".venv/bin/vng")
    probe = [vng_bin, "--run", kernel, "--force-9p", "--memory", "256M", "--verbose", "--exec", f"echo {KVM_OK}"]
    accel = (
        Accel("tcg", "HILRIG_VM_ACCEL=tcg")
        if os.environ.get("HILRIG_VM_ACCEL") == "tcg"
        else choose_accel(probe, env=vm_env())
    )
    print(f"vm-run: guest under {accel.kind.upper()}: {accel.reason}", file=sys.stderr, flush=True)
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
    cache = PROJECT / ".cache/vm"
    # HILRIG_VM_IMAGES=0: read everything over 9p, as before the images (for comparison).
    images = python_images() if os.environ.get("HILRIG_VM_IMAGES", "1") != "0" else []
    # Read-only virtio-blk disks, through qemu's own options: vng's --disk is virtio-scsi and read/write.
    drives = " ".join(
        f"-drive if=none,id=d{i},file={shlex.quote(str(im.build(cache)))},format=raw,readonly=on"
        f" -device virtio-blk-pci,drive=d{i},serial={im.serial}"
        for i, im in enumerate(images)
    )
    t_setup = time.monotonic() - t0
    env_pass = " ".join(f"{k}={shlex.quote(v)}" for k, v in os.environ.items() if k in ("CI", "HILRIG_REQUIRE_VCAN"))
    # In a file the guest reads, not on the kernel command line: past x86's 2048 bytes the
    # guest kernel panicked at boot ("early exception 0x06").
    script = cache / f"guest-{os.getpid()}.sh"
    lines = [
        "modprobe -a virtio_blk ext4",
        *(im.mount_script() for im in images),
        f"cd {shlex.quote(str(PROJECT))}",
        # The guest's root is read-only: matplotlib, finding no writable config directory,
        # would build its font cache again in every run's report (under emulation, slowly).
        "mkdir -p /tmp/matplotlib && export MPLCONFIGDIR=/tmp/matplotlib",
        f"export PATH={shlex.quote(str(PROJECT / '.venv/bin'))}:$PATH HILRIG_IN_VM=1 {env_pass}",
        "unset PYTHONDONTWRITEBYTECODE",
        f".venv/bin/hilrig vcan && ip link show vcan0 >/dev/null && {{ {shlex.join(cmd)}; }}",
        f"echo {MARK}$?",
    ]
    script.write_text("\n".join(lines) + "\n")
    vng = [
        vng_bin,
        "--run",
        kernel,
        *(["--disable-kvm"] if accel.kind == "tcg" else []),
        "--force-9p",  # bookworm's /usr/lib/qemu/virtiofsd is not the one vng drives: skip 5 s of retries
        "--memory",
        "2G",
        "--cpus",
        "2",
        "--verbose",
        "--exec",
        f"sh {shlex.quote(str(script))}",
        *([f"--qemu-opts={drives}"] if drives else []),  # vng wants it last
    ]
    env = vm_env()
    code: int | None = None
    t_boot = time.monotonic()
    try:
        with subprocess.Popen(vng, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env) as p:
            assert p.stdout is not None
            for line in p.stdout:
                if line.startswith(MARK):
                    code = int(line[len(MARK) :].strip() or 125)
                elif not KERNEL_LINE.match(line):
                    sys.stdout.write(line)
                    sys.stdout.flush()
    finally:
        script.unlink(missing_ok=True)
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
