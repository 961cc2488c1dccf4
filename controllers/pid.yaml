type: pid
description: PID on the neighbourhood error with the common feed-forward (spec §6.1).
params:
  kp: 1.0      # [N/kN per m]
  ki: 0.01     # [N/kN per m·s]
  kd: 16.0     # [N/kN per m/s]
  i_max: 2000  # [m·s]
