type: smc
description: 'Tuned by ''sumo-rail tune'' on paper.yaml at disturbance scale 1.0,
  budget 40, search seed 0: J = 0.4777 (cruise band 0.0469 m/s, position RMS 0.0089
  m, jerk RMS 0.0300 m/s³)'
params:
  lam: 0.08281811640189374
  k1: 16.55650428306377
  k2: 0.0012684243383879307
  switching: sign
  boundary: 0.05
