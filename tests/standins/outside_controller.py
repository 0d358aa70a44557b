"""A third party's controller ECU on the bus: a bare python-can script, importing nothing from hilrig.

It speaks the DBC: a ControllerHeartbeat every 100 ms, and for each Sensor frame a
ServoCommand of the same step (E2E Profile 1), from a PID on the freshest Reference. It
commands nothing until RunControl ARM and stops at RunControl STOP.

    python outside_controller.py BUS_JSON DBC_PATH
"""

import json
import sys
import time

import can
import cantools
import e2e.p01

bus_kwargs, dbc = json.loads(sys.argv[1]), cantools.database.load_file(sys.argv[2])
msgs = {name: dbc.get_message_by_name(name) for name in ("Sensor", "Reference", "ServoCommand", "RunControl")}
heartbeat, command = dbc.get_message_by_name("ControllerHeartbeat"), msgs["ServoCommand"]
ids = {m.frame_id: name for name, m in msgs.items()}
armed, ref, integral, beats, commands, next_beat = False, None, 0.0, 0, 0, 0.0
with can.Bus(**bus_kwargs) as bus:
    print("READY", flush=True)
    while True:
        if time.monotonic() >= next_beat:
            next_beat = time.monotonic() + 0.1
            data = heartbeat.encode({"State": 5, "Counter": beats % 256})
            bus.send(can.Message(arbitration_id=heartbeat.frame_id, data=data, is_extended_id=False))
            beats += 1
        msg = bus.recv(0.05)
        name = ids.get(msg.arbitration_id) if msg is not None else None
        if name is None:
            continue
        s = msgs[name].decode(msg.data)
        if name == "RunControl" and s["Command"] in ("ARM", "STOP"):
            armed = s["Command"] == "ARM"
            if not armed:
                break
        elif name == "Reference":
            ref = s["RefAngle"]
        elif name == "Sensor" and armed and ref is not None:
            error = ref - s["YawAngle"]
            integral += error * 0.01
            u = 9.16 + 0.2 * error + 0.5 * integral - 0.05 * s["YawRate"]
            values = {"CRC": 0, "Counter": commands % 15, "Mode": 1, "Step": s["Step"], "Command": u}
            data = bytearray(command.encode(values))
            commands += 1
            e2e.p01.e2e_p01_protect(data, command.frame_id, increment_counter=False)
            bus.send(can.Message(arbitration_id=command.frame_id, data=data, is_extended_id=False))
