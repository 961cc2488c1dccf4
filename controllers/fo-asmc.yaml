type: fo-asmc
description: Fractional-order adaptive SMC (spec §6.3), RL surface, sign switching as in the paper.
params:
  lam: 0.1
  alpha: 0.9
  k1: 0.2
  k2: 0.02
  switching: sign
  adaptation: true
  mu: [1.0e-3, 1.0e-3, 1.0e-3]
  zeta: [0.1, 0.1, 0.1]
