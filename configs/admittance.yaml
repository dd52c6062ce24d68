# The admittance of each arm (000 eqs. 1-5, Fig. 3) and the env's action denormalisation.
# The paper gives no base gains: these are stated assumptions, calibrated against Tables 4-8
# (docs/calibration.md, which records the procedure). Per axis (x, y, z of the patient frame), both arms:
#   B = damping_nominal + U_B * damping_scale      (N s/m),   U_B = the action's delta-B entry in [-1, 1]
#   K = stiffness_nominal + U_K * stiffness_scale  (N/m),     U_K = the action's delta-K entry
# The bounds are checked at load time so that the full action range keeps B >= damping_min > 0 and
# K >= 0: the env never clamps a gain.
damping_nominal: 800.0
damping_scale: 600.0
damping_min: 150.0
stiffness_nominal: 2000.0
stiffness_scale: 1700.0
# Mass: the robot's apparent mass at the handle (000 eq. 5, robots.py) times this factor.
mass_scale: 1.0
