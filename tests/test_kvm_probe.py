"""tools/vm-run's choice between KVM and TCG: the probe's rules, with stand-in guests.

A KVM guest that answers cannot exist on these hosts (KVM guests hang here), so the
guests are stand-ins: `echo` for a guest that answers, `sleep` for one that hangs. The
timeout, the process-group kill and the verdict cache are the real ones.
"""

import json
import sys
import time

import pytest

from hilrig.paths import PROJECT_DIR

sys.path.insert(0, str(PROJECT_DIR / "tools"))
import vm_run

ANSWERS = [sys.executable, "-c", f"print({vm_run.KVM_OK!r})"]
HANGS = ["sleep", "60"]


@pytest.fixture
def kvm(tmp_path):
    dev = tmp_path / "kvm"
    dev.write_text("")
    return dev


def test_no_dev_kvm_means_tcg_without_a_probe(tmp_path):
    accel = vm_run.choose_accel(["false-probe-never-run"], kvm=tmp_path / "absent", verdict_file=tmp_path / "v.json")
    assert accel.kind == "tcg" and "no " in accel.reason
    assert not (tmp_path / "v.json").exists()


def test_a_guest_that_answers_means_kvm(kvm, tmp_path):
    accel = vm_run.choose_accel(ANSWERS, kvm=kvm, verdict_file=tmp_path / "v.json", timeout=30)
    assert accel.kind == "kvm", accel.reason


def test_a_hung_guest_means_tcg_within_the_timeout_and_the_verdict_is_reused(kvm, tmp_path):
    verdict = tmp_path / "v.json"
    t0 = time.monotonic()
    accel = vm_run.choose_accel(HANGS, kvm=kvm, verdict_file=verdict, timeout=1.0)
    took = time.monotonic() - t0
    assert accel.kind == "tcg" and "did not answer within 1 s" in accel.reason
    assert took < 10, f"the hung probe was not cut off at its timeout ({took:.1f} s)"
    assert json.loads(verdict.read_text())["kind"] == "tcg"
    # The next run asks nothing: a probe that would answer is not even started.
    again = vm_run.choose_accel(ANSWERS, kvm=kvm, verdict_file=verdict, timeout=1.0)
    assert again.kind == "tcg" and again.reason.startswith("cached verdict for this host")


def test_a_verdict_cached_for_another_host_is_not_reused(kvm, tmp_path):
    verdict = tmp_path / "v.json"
    verdict.write_text(json.dumps({"host": "elsewhere", "kind": "tcg", "reason": "hung", "when": "then"}))
    accel = vm_run.choose_accel(ANSWERS, kvm=kvm, verdict_file=verdict, timeout=30)
    assert accel.kind == "kvm"


def test_a_probe_that_exits_without_answering_means_tcg_and_says_how_it_ended(kvm, tmp_path):
    accel = vm_run.choose_accel(["sh", "-c", "echo no virtme-run here; exit 127"], kvm=kvm, verdict_file=tmp_path / "v")
    assert accel.kind == "tcg"
    assert "exited (127) without answering: no virtme-run here" in accel.reason
