"""The protocol's vocabulary, generated from hilrig.dbc by `python -m hilrig.protocol.generate`.

Do not edit: change the DBC and regenerate (a test fails when this file is stale).
"""

from enum import IntEnum


class MessageId(IntEnum):
    """Arbitration ID of every message in the DBC."""

    EmergencyStop = 0x010
    RunControl = 0x080
    OperatorControl = 0x081
    FaultSchedule = 0x082
    LockstepSkip = 0x0F0
    Sensor = 0x100
    Reference = 0x101
    ServoCommand = 0x110
    ServoFeedback = 0x120
    ControllerTelemetry = 0x200
    ControllerTelemetry2 = 0x201
    DryRunCommand = 0x202
    PlantTelemetry = 0x210
    PlantHeartbeat = 0x701
    ControllerHeartbeat = 0x702


class EmergencyStopSource(IntEnum):
    """EmergencyStop.Source, from the DBC's VAL_ table."""

    UNKNOWN = 0
    OPERATOR = 1
    CONDUCTOR = 2
    CONTROLLER = 3
    PLANT = 4


class RunControlCommand(IntEnum):
    """RunControl.Command, from the DBC's VAL_ table."""

    NONE = 0
    ARM = 1
    DISARM = 2
    START = 4
    STOP = 5


class RunControlMode(IntEnum):
    """RunControl.Mode, from the DBC's VAL_ table."""

    NONE = 0
    LOCKSTEP = 1
    REALTIME = 2


class OperatorControlCommand(IntEnum):
    """OperatorControl.Command, from the DBC's VAL_ table."""

    NONE = 0
    ARM = 1
    DISARM = 2


class OperatorControlMode(IntEnum):
    """OperatorControl.Mode, from the DBC's VAL_ table."""

    NONE = 0
    LOCKSTEP = 1
    REALTIME = 2


class ServoCommandMode(IntEnum):
    """ServoCommand.Mode, from the DBC's VAL_ table."""

    DISARMED = 0
    ARMED = 1
    FAILSAFE = 2


class ServoFeedbackStatus(IntEnum):
    """ServoFeedback.Status, from the DBC's VAL_ table."""

    NORMAL = 0
    FAILSAFE = 1


class ControllerTelemetryGuard(IntEnum):
    """ControllerTelemetry.Guard, from the DBC's VAL_ table."""

    OK = 0
    HOLD = 1
    LATCHED = 2


class PlantHeartbeatState(IntEnum):
    """PlantHeartbeat.State, from the DBC's VAL_ table."""

    STOPPED = 4
    OPERATIONAL = 5
    PREOPERATIONAL = 127


class ControllerHeartbeatState(IntEnum):
    """ControllerHeartbeat.State, from the DBC's VAL_ table."""

    STOPPED = 4
    OPERATIONAL = 5
    PREOPERATIONAL = 127
