# Simulation settings of the plant (owner of the clock) and the metrics node.
/**/plant:
  ros__parameters:
    rate: 1000.0  # Hz
    duration: 10.0  # s
    mode: passive
    lockstep: true
    realtime: false
    rate_factor: 1.0
/**/iso_metrics:
  ros__parameters:
    alpha: 10000.0  # penalty factor of eq. 17
