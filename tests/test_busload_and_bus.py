"""Bus-load figures and bus selection."""

import os
from pathlib import Path

import pytest
from helpers import PAPER

from hilrig.bus import BusConfig, enlarge_receive_buffer, free_udp_port, has_socketcan, loopback_bus, open_bus, pick_bus
from hilrig.errors import BusError
from hilrig.protocol.binding import hilrig_binding, load_binding
from hilrig.protocol.busload import Periodic, bus_load, frame_bits, is_telemetry, run_frames
from hilrig.run.supervisor import bus_load_figures
from hilrig.scenario import load_scenario


def test_frame_bits_match_the_kernel_figures():
    assert frame_bits(8, worst_case_stuffing=False) == 111
    assert frame_bits(8) == 135
    assert frame_bits(0) == 34 + 8 + 13


def test_paper_scenario_load_at_500_kbit():
    fig = bus_load_figures(load_scenario(PAPER), 500_000)
    # 7 eight-byte frames per 10 ms plus two 2-byte heartbeats at 10 Hz, all worst-case stuffed.
    assert fig["worst_case_load"] == pytest.approx((700 * 135 + 20 * frame_bits(2)) / 500_000)
    assert fig["frames_per_s"] == pytest.approx(720)
    assert bus_load([Periodic(8, 1000.0)], 1_000_000) == pytest.approx(0.135)


def test_telemetry_is_what_only_the_monitor_reads_and_decimating_it_cuts_its_share_of_the_load():
    telemetry = {m.name for m in hilrig_binding().db.messages if is_telemetry(m)}
    assert telemetry == {"PlantTelemetry", "ControllerTelemetry", "ControllerTelemetry2"}
    every_step = run_frames(0.001, 0.1)
    decimated = run_frames(0.001, 0.1, telemetry_every=10)
    assert sum(f.per_step for f in every_step) == 7 and sum(f.per_step for f in decimated) == 4
    assert sorted(f.rate_hz for f in decimated if f.telemetry) == pytest.approx([100.0] * 3)
    # At 1 kHz, three 8-byte frames a step go at 100 Hz: 2700 of their 3000 frames a second are spared.
    saved = bus_load(every_step, 1_000_000) - bus_load(decimated, 1_000_000)
    assert saved == pytest.approx(3 * 900 * 135 / 1_000_000)
    sc = load_scenario(PAPER)
    sc = sc.model_copy(update={"timing": sc.timing.model_copy(update={"telemetry_every": 5})})
    assert bus_load_figures(sc, 500_000)["frames_per_s"] == pytest.approx(720 - 3 * 80)


def test_a_29_bit_frame_carries_20_bits_more_before_stuffing():
    assert frame_bits(8, worst_case_stuffing=False, extended=True) == 131
    assert frame_bits(4, extended=True) == 54 + 32 + (54 + 32 - 1) // 4 + 13


def test_a_rigs_own_dbc_counts_its_own_frames_in_place_of_hilrigs_sensor_and_command():
    fig = bus_load_figures(load_scenario(PAPER), 500_000, load_binding("rig_example"))
    # hilrig's ServoFeedback, PlantTelemetry and the two controller telemetries (8 bytes,
    # 11-bit) each step; the rig's YawAngleMsg (4 bytes), YawRateMsg (2), ServoCmd (3) and
    # YawSetpoint (5, in place of hilrig's Reference) each step, its ServoFb (2) every 20 ms
    # and its RigStop (1) every 100 ms, all 29-bit; two heartbeats.
    bits = (
        400 * frame_bits(8)
        + 100
        * (
            frame_bits(4, extended=True)
            + frame_bits(2, extended=True)
            + frame_bits(3, extended=True)
            + frame_bits(5, extended=True)
        )
        + 50 * frame_bits(2, extended=True)
        + 10 * frame_bits(1, extended=True)
        + 20 * frame_bits(2)
    )
    assert fig["worst_case_load"] == pytest.approx(bits / 500_000)
    assert fig["frames_per_s"] == pytest.approx(400 + 400 + 50 + 10 + 20)


def test_pick_bus_names_its_reason():
    choice = pick_bus()
    if has_socketcan():
        pytest.skip("this host has SocketCAN; the vcan group covers it")
    assert choice.config.interface == "udp_loopback"
    assert "no SocketCAN" in choice.reason and "this host only" in choice.reason


def test_missing_interface_gets_a_fix():
    with pytest.raises(BusError, match=r"socketcan.*vcan"):
        open_bus(BusConfig(interface="socketcan", channel="vcan7"))
    with pytest.raises(BusError, match=r"not available|cannot open"):
        open_bus(BusConfig(interface="nosuchinterface", channel="x"))


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() != 0, reason="SO_RCVBUFFORCE needs CAP_NET_ADMIN (root)")
def test_a_listeners_receive_buffer_is_forced_past_rmem_max_when_privileged():
    # Python's socket module has no SO_RCVBUFFORCE: looked up by name, the force was never
    # tried, and a node's buffer was capped at net.core.rmem_max (212992 in the VM's guest).
    # Asked for more than rmem_max: unforced, the kernel caps it there (and doubles it).
    rmem_max = int(Path("/proc/sys/net/core/rmem_max").read_text())
    wanted = 2 * rmem_max + (1 << 20)
    with open_bus(loopback_bus(free_udp_port())) as bus:
        size = enlarge_receive_buffer(bus, wanted)
    assert size >= wanted, (size, rmem_max)
