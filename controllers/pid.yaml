type: pid
description: 'Tuned by ''sumo-rail tune'' on paper.yaml at disturbance scale 1.0,
  budget 40, search seed 0: J = 0.6622 (cruise band 0.0537 m/s, position RMS 0.1252
  m, jerk RMS 0.0199 m/s³)'
params:
  kp: 21.544285614375948
  ki: 0.06368840392010575
  kd: 1417.6541263266602
  i_max: 2000.0
