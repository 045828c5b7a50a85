# Full state of the 8-DOF car at one plant step, with derived signals.
# Derived signals (accelerations, jerks) are evaluated at t_k with the force
# that acted just before t_k (the value a sensor sampled at t_k sees before
# the controller answers this state).
# Corner order: 1 front-left, 2 rear-left, 3 front-right, 4 rear-right.
# Signs: z up, roll phi positive when the left side rises, pitch theta
# positive when the rear rises (nose down); see susp_ros/core/model.py.
std_msgs/Header header        # stamp: sim time t_k (s); frame_id: "base_link"
uint32 episode_id             # episode this state belongs to (-)
uint64 step                   # plant step index k, t = k * dt (-)

float64 seat_displacement     # passenger seat vertical displacement Zp (m)
float64 seat_velocity         # seat vertical velocity dZp/dt (m/s)
float64 seat_acceleration     # seat vertical acceleration d2Zp/dt2 (m/s^2)
float64 seat_jerk             # seat vertical jerk d3Zp/dt3 (m/s^3)

float64 body_displacement     # sprung-mass bounce at the CG Z (m)
float64 body_velocity         # sprung-mass bounce velocity dZ/dt (m/s)
float64 body_acceleration     # sprung-mass bounce acceleration at the CG (m/s^2)
float64 body_jerk             # sprung-mass bounce jerk at the CG (m/s^3)

float64 roll                  # sprung-mass roll angle phi (rad)
float64 roll_rate             # roll rate dphi/dt (rad/s)
float64 roll_acceleration     # roll acceleration (rad/s^2)
float64 pitch                 # sprung-mass pitch angle theta (rad)
float64 pitch_rate            # pitch rate dtheta/dt (rad/s)
float64 pitch_acceleration    # pitch acceleration (rad/s^2)

float64[4] wheel_displacement # unsprung-mass vertical displacement Z_i (m)
float64[4] wheel_velocity     # unsprung-mass vertical velocity dZ_i/dt (m/s)
float64[4] suspension_travel  # body corner minus wheel displacement (m), positive = extension
float64[4] tyre_deflection    # wheel minus road elevation Z_i - Q_i (m), negative = compression
float64[4] road_elevation     # road elevation Q_i used at this step (m)
float64[4] actuator_force     # actuator force F_i that acted over the step ending at t_k, zero at k = 0 (N);
                              # with the actuator's lag (vehicle.actuator_bandwidth_hz) the force it delivers at t_k
float64[4] element_force      # force of the nonlinear suspension elements at t_k beyond the linear spring and
                              # damper (curves, bump and rebound stops), body up positive; zero for the linear car (N)

float64[16] x                 # raw state X1..X16 = Zp, Zp', Z, Z', phi, phi', theta, theta', Z1, Z1', Z2, Z2', Z3, Z3', Z4, Z4' (SI: m, m/s, rad, rad/s)
