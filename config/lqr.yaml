# Default LQR of the active suspension: log10 of the diagonal of the state weight Q, R = r I.
/**/controller:
  ros__parameters:
    rate: 1000.0  # Hz, must divide the plant rate
    force_limit: 0.0  # N, 0 = unlimited (the paper's 25 N is far too small to matter)
# The weights are shared (/**): the controller and the evaluator nodes read them.
/**:
  ros__parameters:
    lqr:
      r: 1.0
      log_weight:
        seat_disp: 11.3
        seat_vel: 9.08
        body_disp: 0.0
        body_vel: 9.48
        roll: 12.25
        roll_rate: 9.6
        pitch: 12.25
        pitch_rate: 9.6
        wheel_disp: 0.0
        wheel_vel: 0.0
