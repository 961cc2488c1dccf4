type: smc
description: 'Tuned by ''sumo-rail tune'' on paper.yaml at disturbance scale 1.0,
  budget 64, search seed 0: J = 0.4935 (cruise band 0.0486 m/s, position RMS 0.0074
  m, jerk RMS 0.0296 m/s³)'
params:
  lam: 0.10693084475622013
  k1: 14.575095845142307
  k2: 0.002973633857566504
  switching: sign
  boundary: 0.05
