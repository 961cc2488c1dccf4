type: fo-asmc
description: 'Tuned by ''sumo-rail tune'' on paper.yaml at disturbance scale 1.0,
  budget 64, search seed 0: J = 0.5091 (cruise band 0.0474 m/s, position RMS 0.0348
  m, jerk RMS 0.0283 m/s³)'
params:
  lam: 0.055643639995415085
  alpha: 0.9
  k1: 15.95810116059604
  k2: 0.00021558898615286752
  switching: sign
  boundary: 0.05
  adaptation: true
  mu:
  - 0.014372902055857647
  - 1.5275695669951798e-06
  - 1.6235195738071843e-10
  zeta:
  - 0.0695753714951708
  - 654.6346703980621
  - 6159457.613775367
  theta0: null
  memory: soe
  horizon: 10000.0
