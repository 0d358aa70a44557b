# The working default: the enhanced MFAC (23) at Ts = 10 ms.
# Every departure from the paper's printed values is named in docs/paper-reproduction.md,
# with its measured effect. In short:
#   output          y = phi + c r (paper: y = phi), reference y* = phi_d + c phi_d_dot
#   estimator_gain  0.09 (paper: 2)   alpha 660 (paper: 0.01)
#   observer_gain   0.83 (paper: 0.9) zeta 0.0 (paper: 0.75)    Ts 0.01 s (paper: 1 s)
type: enhanced_mfac
sample_time: 0.01
trim: 9.16                # upper-branch trim at phi = 5 deg, where the PPD is positive
output_limits: [0.0, 20.0]
output: {kind: angle_plus_rate, c: 1.7}
observer_gain: 0.83
mu: 0.1                   # as printed
estimator_gain: 0.09
alpha: 660.0
rate_bound: 0.2           # as printed: delta = 0.2 deg per sample
reset_threshold: 1.0e-10  # as printed
ppd_initial: 10.0         # as printed
zeta: 0.0
