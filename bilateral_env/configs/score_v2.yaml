# The spastic patient's (v2 ids) score and per-step reward (bilateral_env/metrics.py, ScoreConfig).
# The v1 score (score.yaml) with the two changes of issue 20's review, decided and written here before
# any policy was scored on the v2 patient; the weights are score.yaml's, as the clinical aims set them.
#
# 1. The force term counts the time above the comfortable force beside the mean force: each step a
#    hand's push is above force_comfort_n adds force_comfort_n (one unit of the force scale) to that
#    hand's force error, weighted like the hands' forces. A mean over the exercise averages a 2-s spasm peak or a catch
#    away; what a clinician reads, and what hurts, is how long the arm is forced beyond comfort
#    (discomfort and pain rise with the force-time above a threshold). 25 N: 000 II.C.2's comfortable
#    force (the patient model's max_force), the force term's own scale.
# 2. master_slave_mm: 10 mm, as intention_mm: the patient's sense of the two hands' positions (~1-2 cm,
#    Goble 2010) is the criterion of synchronisation a patient can feel; v1's 1 mm (a robot's
#    synchronisation error, 000 Tables 4-8) made a millimetre between the hands cost 4.3 x a millimetre
#    off the patient's own path.
families:
  passive: {tracking: 0.5, force: 0.3, jerk: 0.2}
  active: {intention: 0.5, force: 0.3, jerk: 0.2}
  self: {intention: 0.35, master_slave: 0.15, force: 0.3, jerk: 0.2}
scales:
  tracking_mm: 10.0
  intention_mm: 10.0
  master_slave_mm: 10.0
  force_n: 25.0
  jerk_m_s3: 1.0
stop_cost: 3.0
force_comfort_n: 25.0
