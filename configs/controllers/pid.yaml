# PID on the yaw angle, derivative on the gyro rate, around the upper-branch trim.
type: pid
sample_time: 0.01
trim: 9.16
output_limits: [0.0, 20.0]
kp: 0.5
ki: 0.5
kd: 0.1
