# The paper's Table 3 design paper-sa-passive (passive). design.* and mode belong to the plant.
/**/plant:
  ros__parameters:
    mode: passive
    design:
      kp: 98946.0  # N/m
      cp: 596.0  # N s/m
      kf: 96830.0  # N/m
      cf: 2458.0  # N s/m
      kr: 52331.0  # N/m
      cr: 2281.0  # N s/m
