type: smc
description: >
  The paper's printed sliding-mode values (λ = 15, k1 = 0.75, k2 = 0.5; the
  paper gives one set for its sliding-mode laws), taken literally in this
  project's SI units (σ in m/s, k2 in m/s²). Kept for reference; see
  docs/calibration.md for what it gives.
params:
  lam: 15.0
  k1: 0.75
  k2: 0.5
  switching: sign
