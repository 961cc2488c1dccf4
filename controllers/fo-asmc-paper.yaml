type: fo-asmc
description: >
  The paper's printed values (k1 = 0.75, k2 = 0.5, λ = 15, α = 0.9,
  μ = 1e-3, ζ = 0.1, θ̂(0) = θ*), taken literally in this project's SI units
  (σ in m/s, k2 in m/s², raw Davis coefficients). Kept for reference: with
  the 0.5 s actuator lag and the raw-coefficient adaptation rates it is not
  a usable tuning (see docs/calibration.md for what it gives).
params:
  lam: 15.0
  alpha: 0.9
  k1: 0.75
  k2: 0.5
  switching: sign
  adaptation: true
  mu: [1.0e-3, 1.0e-3, 1.0e-3]
  zeta: [0.1, 0.1, 0.1]
