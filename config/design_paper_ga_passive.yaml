# The paper's Table 3 design paper-ga-passive (passive). design.* and mode belong to the plant.
/**/plant:
  ros__parameters:
    mode: passive
    design:
      kp: 98935.0  # N/m
      cp: 615.0  # N s/m
      kf: 96861.0  # N/m
      cf: 2460.0  # N s/m
      kr: 52310.0  # N/m
      cr: 2281.0  # N s/m
