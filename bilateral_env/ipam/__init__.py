"""Paper 004's system (iPAM): one arm held by two robots, controlled in the arm's own coordinates.

- ``arm_model``: the 6-DoF upper-limb model of 004 Table I, FK to both orthosis centres (004 eq. 2-3),
  Jacobians, the Jacobian-transpose IK (004 eq. 4) and the force map (004 eq. 6).
- ``control``: the joint-space admittance (004 eq. 5) and the assistance levels of 004 Table IV.
- ``scene``/``physics``: MuJoCo: the arm's six joints and two UR5s holding the orthosis centres.
- ``movement``: the therapist-recorded movement (record, store, replay on other arm sizes).
- ``watchdog``: 004 III.C's soft and hard shutdowns and the patient's stop.
- ``episode``: one episode at fixed gains and its measures (the Table IV report's and the records').
- ``records``: the patients' records in SQLite (004 II.A.1, III.A).
- ``env``: the Gymnasium env (``IpamHandToMouth-v1``).

Nothing heavy is imported here.
"""
