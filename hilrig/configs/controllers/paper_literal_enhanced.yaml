# The enhanced MFAC (23) with every parameter exactly as printed in section 4 of the paper.
# y = yaw angle, Ts = 1 s. The trim is not printed; 9.16 deg is the upper-branch trim at
# phi = 5 deg, the branch the paper's positive initial PPD fits.
type: enhanced_mfac
sample_time: 1.0
trim: 9.16
output_limits: [-30.0, 30.0]
output: {kind: angle}
observer_gain: 0.9      # "k_c = 0.9", read as the observer gain K of (11)
mu: 0.1
estimator_gain: 2.0     # the 2 of (14)
alpha: 0.01
rate_bound: 0.2         # delta of (23)
reset_threshold: 1.0e-10  # the second "delta = 1e-10", read as the PPD reset threshold
ppd_initial: 10.0
zeta: 0.75
