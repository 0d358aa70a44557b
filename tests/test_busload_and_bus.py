"""Bus-load figures and bus selection."""

import pytest
from helpers import PAPER

from hilrig.bus import BusConfig, has_socketcan, open_bus, pick_bus
from hilrig.errors import BusError
from hilrig.protocol.busload import bus_load, frame_bits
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
    assert bus_load([(8, 1000.0)], 1_000_000) == pytest.approx(0.135)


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
