# hilrig's own DBC as a binding: what every node speaks unless given another.
# Periods come from the DBC's GenMsgCycleTime. Step: the platform's step number, which
# lockstep pairs each command with its sensor frame by.
dbc: ../../protocol/hilrig.dbc
trigger: Sensor
messages:
  Sensor: {protection: e2e_p01, step: Step, fixed: {Status: 0}}
  ServoCommand: {protection: e2e_p01, step: Step, fixed: {Mode: ARMED}}
  ServoFeedback: {protection: e2e_p01, step: Step, fixed: {Status: NORMAL}}
  Reference: {protection: e2e_p01, step: Step, fixed: {Status: 0}}
signals:
  yaw_angle: {message: Sensor, signal: YawAngle}
  yaw_rate: {message: Sensor, signal: YawRate}
  servo_command: {message: ServoCommand, signal: Command}
  servo_feedback: {message: ServoFeedback, signal: Position}
  # The conductor's reference, keyed by the run step (mod 256) and sent ahead of time.
  reference: {message: Reference, signal: RefAngle}
  reference_rate: {message: Reference, signal: RefRate}
# The platform's failsafe status, which a run judges: failsafe unasked is no pass.
servo_status: {message: ServoFeedback, signal: Status, normal: NORMAL}
