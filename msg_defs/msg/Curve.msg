# A measured curve y(x) of the nonlinear car, piecewise linear between its points
# (susp_ros/core/nonlinear/options.py: Curve); no points = the linear element.
string source     # the CSV file it was read from, for the record (-)
float64[] x       # abscissae, increasing: extension rate (m/s) of a damper curve, extension (m) of a spring curve
float64[] y       # the force per unit of the design's coefficient: m/s (damper, N per N s/m), m (spring, N per N/m)
