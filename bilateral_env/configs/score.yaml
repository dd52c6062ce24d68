# The benchmark's score and the env's per-step reward (bilateral_env/metrics.py, ScoreConfig; issue 11).
#
# Per step t, errors in physical units, each the mean over the two handles (the slave's mapped into
# the master's frame): tracking |RT - handle| (mm), intention |intended hand path - handle| (mm),
# master_slave |master - slave| (mm), force |the patient's push on the handle| (N), jerk |d^3 p / dt^3|
# of the handle's path at the 10 Hz samples (m/s^3). The step's cost is c_t = sum_i w_i e_i,t / scale_i
# (linear: no term saturates, so a better schedule always shows), the reward r_t = -c_t / n_nominal,
# and a protective stop also costs stop_cost for each of the nominal steps the episode does not reach.
# An episode's score sum_t r_t = -(its mean cost over the exercise's nominal length) <= 0.
#
# Weights per family, from the clinical aim of each protocol (000 II.C) and the training measures of
# 002 and 004; fixed before any policy was scored, never tuned to make one win:
# - passive (000 II.C.1: the robot moves the relaxed, often spastic arm through its range): the arm on
#   its path (tracking 0.5), without forcing it through spasms and stretch reflexes (force 0.3: 004
#   II's comfort and safety; ISO/TS 15066's pain onset is well above, so this is comfort, not safety),
#   smoothly (jerk 0.2: smooth, minimum-jerk-like motion is the aim of 002's training and the mark of
#   recovery, Rohrer et al. 2002).
# - active (000 II.C.2: the patient leads with a comfortable force, the robot assists as needed): the
#   hands where the patient means them to be (intention 0.5), at low interaction force (force 0.3: the
#   patient must not have to fight the robot; 000 II.C.2's "comfortable amount of force"), smoothly
#   (jerk 0.2).
# - self (000 II.C.3: the unaffected arm drives both): the patient's own path (intention 0.35) with the
#   two hands together (master_slave 0.15: 000 Tables 8-9's M-S error is this protocol's criterion),
#   force 0.3 and jerk 0.2 as above.
families:
  passive: {tracking: 0.5, force: 0.3, jerk: 0.2}
  active: {intention: 0.5, force: 0.3, jerk: 0.2}
  self: {intention: 0.35, master_slave: 0.15, force: 0.3, jerk: 0.2}
# The error that costs one unit:
scales:
  tracking_mm: 10.0       # a 1 cm departure from the prescribed hand path: the hand-position sense
                          # of the arm is ~1-2 cm (2-4 deg at the joints; Goble 2010), so below it the
                          # patient does not feel the path as wrong
  intention_mm: 10.0      # the same sense, for the patient's own intended path
  master_slave_mm: 1.0    # paper 000's M-S errors are 0.5-1.2 mm RMS (Tables 4-8): 1 mm is a robot's
                          # synchronisation error, not a patient's
  force_n: 25.0           # the comfortable force of 000 II.C.2 (the patient model's max_force)
  jerk_m_s3: 1.0          # a 1 mm jump of a hand within one 100 ms step; a minimum-jerk reach of
                          # 80 mm in 1.5 s peaks at 1.4 m/s^3
# The gate: each nominal step a protective stop forfeits costs this much, three units on every term:
# more per step than any reference policy's mean cost (bilateral-bench benchmark's report), so a stop
# never pays.
stop_cost: 3.0
