"""Frames to Rerun: the monitor's pipeline, fed live from a bus or from a frame log."""

from __future__ import annotations

import math
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import can
import yaml

from hilrig.errors import ProtocolError
from hilrig.observe.channels import ChannelMapper
from hilrig.observe.recorder import Recorder
from hilrig.protocol.decoding import FrameDecoder


def pump(
    messages: Iterable[can.Message], mapper: ChannelMapper, recorder: Recorder, record_from: float = -math.inf
) -> dict[str, Any]:
    """Decode (with the mapper's binding), map and record every message; returns the decoder's tally.

    Messages stamped before *record_from* are mapped (they set its step count) but not recorded.
    """
    dec = FrameDecoder(mapper.binding)
    for msg in messages:
        f = dec.decode(msg)
        if not isinstance(f, ProtocolError):
            samples = mapper.feed(f, msg.timestamp, len(msg.data))
            if msg.timestamp >= record_from:
                recorder.add(samples)
    recorder.flush()
    return dec.tally.as_dict()


def run_settings(run_dir: Path) -> dict[str, Any]:
    """sample_time, deadline and bitrate of a run, from its config.yaml (defaults without one)."""
    out: dict[str, Any] = {"sample_time": 0.01, "deadline_s": None, "bitrate": 500_000}
    cfg_path = run_dir / "config.yaml"
    if cfg_path.exists():
        cfg = yaml.safe_load(cfg_path.read_text())
        sc = cfg.get("scenario", {})
        out["sample_time"] = sc.get("sample_time", 0.01)
        out["deadline_s"] = sc.get("timing", {}).get("deadline_s")
        out["bitrate"] = cfg.get("bus", {}).get("bitrate", 500_000)
    return out
