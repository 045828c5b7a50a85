# The nonlinear car's elements (susp_ros/core/nonlinear/options.py: CarOptions; the plant's vehicle.*
# option parameters). Every one off (false, zero stiffnesses, no curve points, zero bandwidth) is the
# linear car. Axles: front (wheels 1, 3), rear (wheels 2, 4). The defaults are CarOptions()'s (a test keeps
# them equal): a message nobody filled in is the linear car with the default stop clearances.
bool tyre_liftoff                     # unilateral tyre: it pushes, never pulls (-)
float64 bump_stop_clearance_front 0.08    # travel in bump from the static ride height before the stop (m)
float64 bump_stop_clearance_rear 0.08 # (m)
float64 bump_stop_k_front             # bump stop linear stiffness, 0 with k3 = 0: no stop (N/m)
float64 bump_stop_k_rear              # (N/m)
float64 bump_stop_k3_front            # bump stop cubic (progressive) stiffness (N/m^3)
float64 bump_stop_k3_rear             # (N/m^3)
float64 rebound_stop_clearance_front 0.1  # travel in rebound from the static ride height before the stop (m)
float64 rebound_stop_clearance_rear 0.1   # (m)
float64 rebound_stop_k_front          # rebound stop linear stiffness (N/m)
float64 rebound_stop_k_rear           # (N/m)
float64 rebound_stop_k3_front         # rebound stop cubic stiffness (N/m^3)
float64 rebound_stop_k3_rear          # (N/m^3)
Curve damper_curve_front              # damper force per unit of cf against the extension rate (m/s against m/s)
Curve damper_curve_rear               # the same, per unit of cr
Curve spring_curve_front              # spring force per unit of kf against the extension (m against m)
Curve spring_curve_rear               # the same, per unit of kr
float64 actuator_bandwidth_hz         # first-order lag bandwidth of the actuator, 0 = ideal (Hz)
float64 actuator_rate_limit           # limit of the delivered force's rate, 0 = none (N/s)
