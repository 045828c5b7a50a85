# Complete result of one episode: the paper's Table 3 metrics, the 17
# constraints g1..g17, the penalty objective (eqs. 16-17) and the design.
# Corner order of every [4] array: 1 FL, 2 RL, 3 FR, 4 RR.
std_msgs/Header header          # stamp: sim time at the end of the episode (s)
uint32 episode_id               # episode id given in the goal (-)
bool success                    # false if the episode failed (see message)
string message                  # why the episode failed, empty on success
string mode                     # "passive" or "active"
float64 duration                # simulated duration (s)
uint64 steps                    # number of plant steps integrated (-)
Design design                   # the design that was simulated
CarOptions car                  # the nonlinear car's elements that were simulated (the reset's; all off: the linear car)

float64 seat_wrms               # ISO 2631-1 Wk-weighted RMS seat acceleration (m/s^2)
float64 body_wrms               # Wk-weighted RMS sprung-mass acceleration at the CG (m/s^2)
float64 seat_acc_max            # max |seat acceleration| (m/s^2)
float64 body_acc_max            # max |sprung-mass acceleration| (m/s^2)
float64 seat_disp_max           # max |seat displacement| (m)
float64 body_disp_max           # max |sprung-mass bounce| (m)
float64 pitch_max_rad           # max |pitch angle| (rad)
float64 pitch_max_deg           # the same in degrees (deg)
float64 pitch_acc_max           # max |pitch acceleration| (rad/s^2)
float64 roll_max_rad            # max |roll angle| (rad)
float64 roll_max_deg            # the same in degrees (deg)
float64 roll_acc_max            # max |roll acceleration| (rad/s^2)
float64[4] travel_max           # max |suspension travel| per corner (m)
float64[4] wheel_disp_max       # max |wheel displacement| ("road holding") per corner (m)
float64[4] tyre_defl_max        # max |tyre deflection| per corner (m)
float64 seat_jerk_max           # max |seat jerk| (m/s^3)
float64 body_jerk_max           # max |sprung-mass jerk| (m/s^3)
float64 natural_freq_hz         # damped frequency of the lowest body mode, passive (Hz)
float64 front_ride_freq_hz      # front corner ride frequency (Hz), used by g17
float64 rear_ride_freq_hz       # rear corner ride frequency (Hz), used by g17
float64[4] tyre_load_ratio_max  # max dynamic tyre load / static wheel load per corner (-)
float64[4] actuator_force_max   # max |actuator force| per corner (N)
float64[4] actuator_force_rms   # RMS actuator force per corner (N)
float64[4] actuator_power_mean  # mean mechanical power |F_i (zb_i' - zw_i')| per corner (W)
float64[4] actuator_power_max   # peak mechanical power |F_i (zb_i' - zw_i')| per corner (W)
float64 seat_mtvv               # ISO 2631-1 MTVV of the weighted seat acceleration, 1 s (m/s^2)
float64 seat_vdv                # ISO 2631-1 vibration dose value, seat (m/s^1.75)
float64 seat_crest_factor       # peak / RMS of the weighted seat acceleration (-)
float64 body_mtvv               # MTVV of the weighted sprung-mass acceleration (m/s^2)
float64 body_vdv                # vibration dose value, sprung mass at the CG (m/s^1.75)

# contact and validity (issue 19); with vehicle.tyre_liftoff off they say when the linear tyre pulled the wheel down
float64[4] time_airborne        # time each wheel spent off the road, gap interpolated between samples (s)
uint32[4] liftoffs              # contact-to-air transitions per wheel (-)
float64[4] gap_max              # largest gap between tyre and road per wheel, 0 if it never left (m)
float64[4] first_liftoff_t      # first lift-off per wheel, NaN if never (s)
float64[4] travel_beyond_stops  # largest travel beyond the bump or rebound stop clearance per wheel, 0 within (m)
string[] validity               # one line per way the model was not true to the car, naming the option that models it (-)

float64[17] g                   # constraint values g1..g17, feasible when all <= 0 (units of each constraint)
float64 objective               # penalised objective Y = f + alpha * sum(max(0, g_i)) (m/s^2)
bool feasible                   # true if every g_i <= 0
