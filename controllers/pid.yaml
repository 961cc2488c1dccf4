type: pid
description: 'Tuned by ''sumo-rail tune'' on paper.yaml at disturbance scale 1.0,
  budget 64, search seed 0: J = 0.5076 (cruise band 0.0469 m/s, position RMS 0.0386
  m, jerk RMS 0.0250 m/s³)'
params:
  kp: 44.482151461257736
  ki: 0.002473015962752937
  kd: 1867.7765982683152
  i_max: 2000.0
