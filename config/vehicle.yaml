# The paper's vehicle (Table 1). In the episode graph the plant owns it and sends it to the other
# nodes with every episode reset; the section is shared (/**) so that evaluator nodes (batch
# back-end, any name) read it too. Nodes that do not declare vehicle.* ignore it.
# Seat: xp ahead of and yp to the right of the CG; w is the half track (2W = 1.450 m).
/**:
  ros__parameters:
    use_sim_time: true
    vehicle:
      mp: 100.0  # kg
      m: 2160.0  # kg
      m_front: 85.0  # kg
      m_rear: 60.0  # kg
      ix: 946.0  # kg m^2
      iy: 4140.0  # kg m^2
      kt: 200000.0  # N/m
      ct: 0.0  # N s/m
      a: 1.524  # m
      b: 1.156  # m
      w: 0.725  # m
      xp: 0.234  # m
      yp: 0.375  # m
