# The paper's Table 3 design paper-ga-active (active). design.* and mode belong to the plant.
/**/plant:
  ros__parameters:
    mode: active
    design:
      kp: 95161.0  # N/m
      cp: 415.0  # N s/m
      kf: 78158.0  # N/m
      cf: 2012.0  # N s/m
      kr: 41731.0  # N/m
      cr: 1848.0  # N s/m
