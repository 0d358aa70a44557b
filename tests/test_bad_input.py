"""Bad input gets a clear error that names the problem and its fix, never a traceback."""

import pytest
from helpers import run_hilrig

from hilrig.bus import BusConfig, open_bus
from hilrig.errors import BusError


@pytest.mark.parametrize(
    ("name", "content"),
    [
        ("binary.log", bytes(range(256)) * 8),  # not text at all: a UnicodeDecodeError in python-can's reader
        ("truncated.blf", b"LOGG\\x90\\x00\\x00\\x00"),  # a BLF header cut short
        ("garbage.asc", b"date Mon Dec 14\\nbase hex timestamps absolute\\n 0.1 1 ZZZ Rx d 9 1 2\\n"),
    ],
)
def test_decode_of_a_file_that_is_no_frame_log_names_the_file_and_the_formats(tmp_path, name, content):
    bad = tmp_path / name
    bad.write_bytes(content)
    r = run_hilrig("decode", str(bad), timeout=60)
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr
    assert str(bad) in r.stderr and "candump -L text (.log)" in r.stderr and ".blf" in r.stderr


def test_decode_of_a_missing_file_says_so(tmp_path):
    r = run_hilrig("decode", str(tmp_path / "nope.log"), timeout=60)
    assert r.returncode == 2 and "no such frame log" in r.stderr and "Traceback" not in r.stderr


@pytest.mark.parametrize(
    ("interface", "channel", "fix"),
    [("pcan", "PCAN_USBBUS1", "PCAN-Basic"), ("kvaser", "0", "Kvaser CANlib"), ("slcan", "/dev/ttyACM9", "pyserial")],
)
def test_a_missing_adapter_driver_gets_the_fix_in_its_message(interface, channel, fix):
    # These adapters' drivers are not on this machine: the error a user meets without them.
    with pytest.raises(BusError, match=fix):
        open_bus(BusConfig(interface=interface, channel=channel))
