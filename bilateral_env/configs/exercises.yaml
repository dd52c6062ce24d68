# Exercises of paper 000 section III.B (Fig. 6), defined in the patient frame for the master's hand
# (x forward, y left, z up; origin at the master's shoulder). The slave's target is the master's
# through the protocol's mirror map (protocols.py).
#
# Arc radius: paper 000 section V.A gives the whole flexion/extension trajectory as 565 mm. One
# -60..+60 deg sweep of an arc of radius r is r * 2.094 rad, so r = 0.565 / 2.094 = 0.270 m: the hand
# 0.27 m from the shoulder, i.e. the elbow well flexed (about 135 deg for the mean subject). The same
# radius is used for abduction/adduction. tests/test_trajectories.py checks the 565 mm.
arc_radius: 0.270
turnaround_time: 1.0          # s, raised-cosine velocity blend at each end of a sweep (finite jerk)
exercises:
  flexion:                    # shoulder flexion/extension in the sagittal (x-z) plane
    plane: sagittal
    angle_min_deg: -60.0
    angle_max_deg: 60.0
    speed_deg_s: 10.0
    repetitions: 4
  abduction:                  # shoulder abduction/adduction in the horizontal (x-y) plane (000 Fig. 9: X, Y)
    plane: horizontal
    angle_min_deg: 0.0
    angle_max_deg: 60.0
    speed_deg_s: 10.0
    repetitions: 4
# Self protocol (000 III.B): a square drawn 5 times, no reference. Drawn in the frontal (y-z) plane,
# starting at the arc's 0 deg point, first toward the midline, then up (assumption: the paper's
# Fig. 6(d,e) shows a square but gives neither size, plane nor speed; its subjects stood to push
# harder). Each side is a minimum-jerk segment (Flash & Hogan 1985) of side_time seconds, with a pause
# at each corner; size and speed calibrated against Table 8 (docs/calibration.md).
square:
  side_length: 0.15
  side_time: 1.5
  corner_pause: 0.5
  repetitions: 5
