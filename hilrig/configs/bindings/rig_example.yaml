# An example rig's own DBC bound to hilrig's roles (copy it for your rig).
#
# value_in_hilrig = value_in_dbc * scale + offset, in hilrig's units: deg, deg/s and servo
# deg. Here the rig speaks radians: scale = 180/pi = 57.29577951308232.
# Periods come from the DBC's GenMsgCycleTime unless period_s is given. A value older
# than max_age_s (default 2.5 periods of its message) is a fault: the step runs with no
# sample, under the controller's input guard (held, then failsafe).
dbc: rig_example.dbc
# A control step runs when the angle's frame arrives, with the freshest gyro value (its
# own message, sent just before). `trigger: timer` runs them on the controller's own
# clock at the scenario's sample time instead, in real time (docs/bindings.md).
#
# The gyro may come at half the control rate. Measured on this binding, paper scenario,
# 20 s in real time, two runs each: RMS error after 10 s 0.0207 and 0.0205 deg with the
# gyro at 10 ms, 0.0242 and 0.0234 deg at 20 ms (hilrig's own DBC: 0.0210, 0.0206 deg).
trigger: YawAngleMsg
# The DBC's RigPanel carries the panel's key switch; to arm only while it is at ARM, add
# `RigPanel: {protection: none}` under messages and `arm: {message: RigPanel, signal:
# ArmSwitch, armed: ARM}` (docs/bindings.md).
messages:
  YawAngleMsg: {protection: alive_counter, counter: Alive, fixed: {Status: 0}}
  YawRateMsg: {protection: none}
  ServoCmd: {protection: alive_counter, counter: Alive, fixed: {Enable: FOLLOW}}
  ServoFb: {protection: none}
  YawSetpoint: {protection: alive_counter, counter: Alive}
  RigStop: {protection: none, fixed: {Origin: 0x7F}}
signals:
  yaw_angle: {message: YawAngleMsg, signal: AngleRad, scale: 57.29577951308232}
  yaw_rate: {message: YawRateMsg, signal: RateRadS, scale: 57.29577951308232, max_age_s: 0.02}
  servo_command: {message: ServoCmd, signal: PosMrad, scale: 0.05729577951308232}
  servo_feedback: {message: ServoFb, signal: PosMrad, scale: 0.05729577951308232}
  # The test PC's setpoint, which the conductor sends in the rig's layout. It carries no
  # step, so every control step takes the newest one (sent a step ahead): real time only.
  reference: {message: YawSetpoint, signal: SetpointRad, scale: 57.29577951308232}
  reference_rate: {message: YawSetpoint, signal: SetRateRadS, scale: 57.29577951308232}
# The rig's own emergency stop: every hilrig node hears RigStop at STOP as an E-stop, and
# sends one so (Ctrl-C on an armed controller, `hilrig estop --binding rig_example`).
estop: {message: RigStop, signal: StopRequest, active: STOP}
