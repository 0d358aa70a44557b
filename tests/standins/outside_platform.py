"""A third party's yaw platform on the bus: a bare python-can script, importing nothing from hilrig.

It streams the DBC's Sensor and ServoFeedback frames (E2E Profile 1: counter and CRC) at
100 Hz from its start, whoever listens, and applies the last ServoCommand it heard. Its
status is FAILSAFE (the servo held at trim) until the first command, or ARMED_AFTER seconds
after it (a platform armed by its own switch later than the controller), and from
FAILSAFE_AFTER seconds after it, when given: a platform that fails on its own. No heartbeat,
no reference, no arming, no waiting: what a real rig's sensor node and servo do.

    python outside_platform.py BUS_JSON DBC_PATH SECONDS [FAILSAFE_AFTER [ARMED_AFTER]]
"""

import json
import sys
import time

import can
import cantools
import e2e.p01

bus_kwargs, dbc, seconds = json.loads(sys.argv[1]), cantools.database.load_file(sys.argv[2]), float(sys.argv[3])
failsafe_after = float(sys.argv[4]) if len(sys.argv) > 4 else float("inf")
armed_after = float(sys.argv[5]) if len(sys.argv) > 5 else 0.0
sensor, command = dbc.get_message_by_name("Sensor"), dbc.get_message_by_name("ServoCommand")
feedback = dbc.get_message_by_name("ServoFeedback")
k1, k2, k3, k4, k5, omega = -1.38, -3.33, 63.09, 11.65, -0.14, 1200.0  # the paper's (24)
phi, r, dt, trim = 5.0, 0.0, 0.01, 9.16
th = trim
first_command = None  # the step of the first command heard


def failed(k):
    if first_command is None:
        return True
    return not armed_after <= (k - first_command) * dt < failsafe_after


def send(bus, message, values):
    data = bytearray(message.encode(values))
    e2e.p01.e2e_p01_protect(data, message.frame_id, increment_counter=False)
    bus.send(can.Message(arbitration_id=message.frame_id, data=data, is_extended_id=False))


with can.Bus(**bus_kwargs) as bus:
    print("READY", flush=True)
    t0 = time.perf_counter()
    for k in range(round(seconds / dt)):
        failsafe = failed(k)
        if failsafe:
            th = trim
        send(bus, sensor, {"CRC": 0, "Counter": k % 15, "Status": 0, "Step": k % 256, "YawAngle": phi, "YawRate": r})
        status = "FAILSAFE" if failsafe else "NORMAL"
        send(bus, feedback, {"CRC": 0, "Counter": k % 15, "Status": status, "Step": k % 256, "Position": th})
        while (left := t0 + (k + 1) * dt - time.perf_counter()) > 0:
            msg = bus.recv(left)
            if msg is not None and msg.arbitration_id == command.frame_id:
                first_command = k if first_command is None else first_command
                if not failed(k):
                    th = command.decode(msg.data)["Command"]
        for _ in range(10):  # the physics, by Euler at 1 ms
            accel = k1 * r + k2 * phi + (k3 + k5 * omega + k4 * th) * th
            phi, r = phi + 0.001 * r, r + 0.001 * accel
