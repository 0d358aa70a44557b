"""Bad input gets a clear error that names the problem and its fix, never a traceback."""

import pytest
from helpers import run_hilrig

from hilrig.bus import BusConfig, open_bus
from hilrig.errors import BusError, FrameLogError
from hilrig.observe.frame_log import read_frame_log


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


def test_a_log_still_being_written_is_read_to_its_last_whole_line(tmp_path):
    # A monitor restarted mid-run reads the logger's file as it grows: the half-written
    # last line would parse as a frame with its data cut short (here 2 bytes of 8).
    log = tmp_path / "frames.log"
    whole = "(1.000000) vcan0 100#0102030405060708\n(1.010000) vcan0 100#1112131415161718\n"
    log.write_text(whole + "(1.020000) vcan0 100#2122")
    frames = list(read_frame_log(log, growing=True))
    assert [bytes(m.data) for m in frames] == [bytes(range(1, 9)), bytes(range(0x11, 0x19))]
    # Read as a finished log, the cut line is a frame: what growing=True is there for.
    assert len(list(read_frame_log(log))) == 3
    other = tmp_path / "frames.asc"
    other.write_text("")
    with pytest.raises(FrameLogError, match=r"frames\.asc: a log still being written is read .* candump -L"):
        list(read_frame_log(other, growing=True))
