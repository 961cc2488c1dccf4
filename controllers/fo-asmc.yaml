type: fo-asmc
description: 'Tuned by ''sumo-rail tune'' on paper.yaml at disturbance scale 1.0,
  budget 40, search seed 0: J = 0.5153 (cruise band 0.0468 m/s, position RMS 0.0478
  m, jerk RMS 0.0281 m/s³)'
params:
  lam: 0.041138759264000097
  alpha: 0.9
  k1: 17.185646642521235
  k2: 0.00011863943946327844
  switching: sign
  boundary: 0.05
  adaptation: true
  mu:
  - 0.016343470539179384
  - 1.7370039897097867e-06
  - 1.8461090335952672e-10
  zeta:
  - 0.06118651467586091
  - 575.7039165851754
  - 5416798.1511499155
  theta0: null
  memory: soe
  horizon: 10000.0
