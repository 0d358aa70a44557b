"""Benchmark: how much CPU one write of a frame takes, the figure behind hilrig.nodes.port.WRITE_CPU_S.

A deadline miss whose time went into sending the command was put to the transport. On
these VMs a vCPU taken away by the hypervisor is charged to the thread that was running
(steal reads 0), so a send that "used" milliseconds of CPU may be the host's. This
measures what a send really costs here, on the rig's bus with listeners as in a run:

  bare      bus.send of a frame encoded once (the baseline of this run);
  write     Port.send: the codec's encoding with its E2E counter and CRC, then the send
            (what the controller does for its command);
  flood     the same write while a babbling node floods the bus at 2000 frames/s (the
            babble fault's rate): the kernel's delivery of the frames that come in is
            charged to whoever runs, the send included.

Each phase is paced at one write per 0.5 ms, so that it spans seconds of the host's
stalls as a run does. It prints and saves the medians, p99, p99.9 and max of the CPU
(time.thread_time) and of the wall time of each send, and the medians' ratios to bare.

    .venv/bin/python tools/bench/send_cpu.py [--sends 10000] [--listeners 5]
Writes docs/generated/bench_send_cpu.json.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from hilrig.bus import BusConfig, free_udp_port, loopback_bus, open_bus
from hilrig.nodes.port import Port
from hilrig.paths import PROJECT_DIR
from hilrig.protocol import Codec
from hilrig.protocol.binding import hilrig_binding

#: A write past this much CPU is counted as slow.
WRITE_CPU_S = 0.001
PACE_S = 0.0005
FLOOD_HZ = 2000.0
#: The controller's command, as it sends it.
COMMAND = hilrig_binding().command_signals(1.0)


def _listen(cfg: BusConfig, stop: mp.synchronize.Event) -> None:
    """A node that reads every frame, as the rig's do (the plant, the conductor, the logger...)."""
    with open_bus(cfg) as bus:
        while not stop.is_set():
            bus.recv(0.1)


def _babble(cfg: BusConfig, stop: mp.synchronize.Event) -> None:
    """A babbling node: high-priority frames at FLOOD_HZ."""
    import can

    msg = can.Message(arbitration_id=0x001, data=bytes(8), is_extended_id=False)
    with open_bus(cfg) as bus:
        nxt = time.perf_counter()
        while not stop.is_set():
            bus.send(msg)
            nxt += 1.0 / FLOOD_HZ
            time.sleep(max(nxt - time.perf_counter(), 0.0))


def _measure(send: Callable[[], None], n: int) -> dict[str, float]:
    cpu, wall = np.empty(n), np.empty(n)
    for i in range(n):
        c0, w0 = time.thread_time(), time.perf_counter()
        send()
        wall[i] = time.perf_counter() - w0
        cpu[i] = time.thread_time() - c0
        time.sleep(PACE_S)
    us = lambda a, q: float(np.percentile(a, q) * 1e6)  # noqa: E731
    return {
        "cpu_p50_us": us(cpu, 50),
        "cpu_p99_us": us(cpu, 99),
        "cpu_p999_us": us(cpu, 99.9),
        "cpu_max_us": float(cpu.max() * 1e6),
        "cpu_over_bound": int((cpu > WRITE_CPU_S).sum()),
        "wall_p50_us": us(wall, 50),
        "wall_p999_us": us(wall, 99.9),
        "wall_max_us": float(wall.max() * 1e6),
        "count": n,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sends", type=int, default=10000)
    ap.add_argument("--listeners", type=int, default=5)
    ap.add_argument("--out", default=str(PROJECT_DIR / "docs" / "generated" / "bench_send_cpu.json"))
    args = ap.parse_args()
    cfg = loopback_bus(free_udp_port())
    stop = mp.Event()
    procs = [mp.Process(target=_listen, args=(cfg, stop), daemon=True) for _ in range(args.listeners)]
    for p in procs:
        p.start()
    codec = Codec()
    port = Port(cfg, codec, listens=())
    frame = codec.encode("ServoCommand", COMMAND)
    res: dict[str, dict[str, float]] = {}
    try:
        time.sleep(1.0)  # the listeners' sockets joined the group
        res["bare"] = _measure(lambda: port.bus.send(frame), args.sends)
        res["write"] = _measure(lambda: port.send("ServoCommand", COMMAND), args.sends)
        babbler = mp.Process(target=_babble, args=(cfg, stop), daemon=True)
        babbler.start()
        procs.append(babbler)
        time.sleep(0.5)
        res["flood"] = _measure(lambda: port.send("ServoCommand", COMMAND), args.sends)
    finally:
        stop.set()
        for p in procs:
            p.join(5)
        port.bus.shutdown()
    out = {
        "bus": cfg.model_dump(mode="json"),
        "listeners": args.listeners,
        "write_cpu_bound_us": WRITE_CPU_S * 1e6,
        "phases": res,
        "ratios": {k: res[k]["cpu_p50_us"] / res["bare"]["cpu_p50_us"] for k in res},
        "date": time.strftime("%Y-%m-%d %H:%M:%S"),
    }
    print(f"bus: {cfg.interface}, {args.listeners} listeners, {args.sends} sends a phase, one per {PACE_S * 1e3:g} ms")
    for k, r in res.items():
        print(
            f"{k:6s} cpu p50 {r['cpu_p50_us']:6.1f} us  p99 {r['cpu_p99_us']:6.1f}  p99.9 {r['cpu_p999_us']:7.1f}"
            f"  max {r['cpu_max_us']:8.1f}  over {WRITE_CPU_S * 1e6:.0f} us: {r['cpu_over_bound']:3d}"
            f"   wall p50 {r['wall_p50_us']:6.1f}  max {r['wall_max_us']:8.1f}"
            f"   p50 / bare {out['ratios'][k]:.2f}"
        )
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(out, indent=2) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
