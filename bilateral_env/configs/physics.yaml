# Physics and the low-level joint servo (issue 2 section 3).
timestep: 0.002             # s: the 500 Hz servo period; the 125 Hz CB3 option holds each command 4 steps
# Joint position servo: kp = I w^2, kv = 2 zeta I w with I each joint's inertia at home (pinocchio CRBA
# + armature). The lag kv/kp = 2 zeta / w (6.7 ms here) sets the tracking error at constant speed,
# the dominant part of paper 000's master error; calibrated in issue 4.
servo_bandwidth: 300.0      # rad/s
servo_damping_ratio: 1.0
# The strap between hand and handle: a soft weld (MuJoCo solref time constant), not a rigid merge.
strap_timeconst: 0.02       # s
strap_torquescale: 0.0      # position only: the hand may roll on the bar (no wrist-twisting flips)
# The command link (servo.py; 000 II.A): LabVIEW on a Windows PC -> master over TCP -> slave over
# Modbus TCP. Base latencies plus occasional timing hiccups of the non-real-time PC (s). Stated
# assumptions: the paper reports no timing; calibrated against Tables 4-8 (docs/calibration.md).
link:
  master_latency: 0.002
  slave_extra_latency: 0.008
  hiccup_probability: 0.03
  hiccup_max: 0.04
