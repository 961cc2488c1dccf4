type: smc
description: Ordinary sliding mode control, sign switching, fixed nominal resistance (spec §6.2).
params:
  lam: 0.1     # [1/s]
  k1: 0.2      # [1/s]
  k2: 0.02     # [m/s²]
  switching: sign
