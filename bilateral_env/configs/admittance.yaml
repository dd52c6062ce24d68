# The admittance of each arm (000 eqs. 1-5, Fig. 3): the env's action denormalisation (its gain
# authority) and the nominal gains. Per axis (x, y, z of the patient frame), both arms:
#   B = damping_range[0] * (damping_range[1] / damping_range[0]) ** ((U_B + 1) / 2)     (N s/m)
#   K = stiffness_range[0] * (stiffness_range[1] / stiffness_range[0]) ** ((U_K + 1) / 2) (N/m)
# with U_B, U_K the action's entries in [-1, 1]: a geometric map, equal steps of U = equal gain ratios.
# The ranges (issue 11, gain authority): a scheduler must be able to follow a patient whose intended
# hand path departs 60-100 mm with a comfortable force of at most 25 N (000 II.C.2), i.e. K <= 25 N /
# 0.1 m = 250 N/m and B v <= 25 N at 0.1-0.2 m/s, i.e. B <= 125-250 N s/m; and to hold the arm on its
# reference through the passive arm's drag and spasms, which the paper's stiffest gains (B = 1400,
# K = 3700; the fuzzy scheduler's range below) barely do. The damping's lower bound is the measured
# stability floor of the coupled patient-robot loop under constant U = -1 with margin (186 N s/m in
# the active protocol, 133 passive, 62 self-mimic: scripts/stability_limits.py --params damping_floor);
# the upper bounds keep the admittance's time constant M / B above the servo's 3 ms.
damping_range: [200.0, 3000.0]
stiffness_range: [10.0, 5000.0]
# The paper gives no base gains: B0 and K0 are stated assumptions, calibrated against Tables 4-8
# (docs/calibration.md, which records the procedure). The env starts each episode at them; the fuzzy
# scheduler (configs/fuzzy.yaml, output_scales) moves about them, inside the ranges above.
damping_nominal: 800.0
stiffness_nominal: 2000.0
# Mass: the robot's apparent mass at the handle (000 eq. 5, robots.py) times this factor.
mass_scale: 1.0
