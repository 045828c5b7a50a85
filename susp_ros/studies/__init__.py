"""Design studies: global sensitivity (Sobol, Morris) and Monte Carlo robustness over the parameter table's
factors and the payload (``susp sweep``); no ROS.

:mod:`~susp_ros.studies.space` (factors, distributions, a sample -> an episode),
:mod:`~susp_ros.studies.evaluate` (samples -> metrics through an :class:`~susp_ros.optim.engine.Engine`),
:mod:`~susp_ros.studies.sensitivity`, :mod:`~susp_ros.studies.robustness`.
"""
