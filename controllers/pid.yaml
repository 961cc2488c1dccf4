type: pid
description: 'Tuned by ''sumo-rail tune'' on paper.yaml at disturbance scale 1.0,
  budget 64, search seed 0: J = 0.5978 (cruise band 0.0482 m/s, position RMS 0.1156
  m, jerk RMS 0.0226 m/s³)'
params:
  kp: 25.87416846693557
  ki: 0.040836951573686615
  kd: 1829.5055135214702
  i_max: 2000.0
