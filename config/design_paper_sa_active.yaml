# The paper's Table 3 design paper-sa-active (active). design.* and mode belong to the plant.
/**/plant:
  ros__parameters:
    mode: active
    design:
      kp: 95168.0  # N/m
      cp: 415.0  # N s/m
      kf: 78098.0  # N/m
      cf: 2021.0  # N s/m
      kr: 41698.0  # N/m
      cr: 1863.0  # N s/m
