type: smc
description: 'Tuned by ''sumo-rail tune'' on paper.yaml at disturbance scale 1.0,
  budget 64, search seed 0: J = 0.5829 (cruise band 0.0562 m/s, position RMS 0.0207
  m, jerk RMS 0.0283 m/s³)'
params:
  lam: 0.03140661532528617
  k1: 9.689489420502149
  k2: 0.01712938185639352
  switching: sign
  boundary: 0.05
