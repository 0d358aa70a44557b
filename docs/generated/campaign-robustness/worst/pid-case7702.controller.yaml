type: pid
sample_time: 0.01
trim: 9.16
output_limits:
- 0.0
- 20.0
kp: 9.349
ki: 4.097
kd: 0.4826
