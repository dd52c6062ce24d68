# Paper 004's system (bilateral_env/ipam): one arm held by two robots, joint-space admittance.
# Units as 004 writes them: N, m, s for d1, d2; N m and degrees for theta3-theta6.
arm:
  # The orthoses sit "by the elbow and wrist" (004 II.A.2); the fractions are stated assumptions.
  upper_orthosis_fraction: 0.8      # L_u2 / L_u1 (shoulder to upper orthosis / shoulder to elbow)
  forearm_orthosis_fraction: 0.85   # L_l / forearm length (elbow to lower orthosis)
  # Passive joint impedance, damping (N s/m | N m s/deg) and stiffness (N/m | N m/deg) per DoF.
  # theta3-theta6: 004 Table V (theta3-theta5 share one value, as the table).
  # d1, d2: NOT Table V's 2.3e-3 / 1.8e-3 N s/m and 5.1e-3 / 3.3e-3 N/m, which leave the shoulder
  # free to slide: the two orthosis positions then fix the arm only up to a weak mode (shoulder up
  # and forward with less flexion and more elbow extension, J's smallest singular value ~0.02), and
  # the arm drifted 8 cm along it under the cuffs' compliance (measured; 004's simulation assumed
  # ideal position control, which hides the mode). Stated assumption: 5 N/mm and 60 N s/m, a shoulder
  # girdle held by the trunk, within 004 VI's +-20 mm of shoulder translation.
  passive_damping: [60.0, 60.0, 0.021, 0.021, 0.021, 0.004]
  passive_stiffness: [5000.0, 5000.0, 0.524, 0.524, 0.524, 0.019]
  # Share of the arm's weight the patient carries (voluntary gravity support); 0 = 004's passive arm.
  voluntary_support: 0.0
  # The passive springs' reference and the patient stop's rest posture (on the pad, 004 III.C.3):
  # d1, d2 (m), theta3-theta6 (deg; theta6 = elbow flexion - 90).
  rest_posture: [0.0, 0.0, 10.0, 10.0, 0.0, -50.0]
assistance:
  # 004 Table IV at A = 1: c = 80 N s/m (d1, d2), 0.25 N m s/deg (theta3-theta5); k = 10 000 N/m,
  # 3 A N m/deg. theta6 takes theta3-theta5's values (004 is silent on it).
  damping_high: [80.0, 80.0, 0.25, 0.25, 0.25, 0.25]
  stiffness_high: [10000.0, 10000.0, 3.0, 3.0, 3.0, 3.0]
  # The action's ranges as ratios of the values above (geometric map, control.py): k from 1 % to
  # 100 % of Table IV's high (A = 0.1 is the middle, u = 0); c from 1/2 to 2 times Table IV's
  # (u = 0); below 1/2 the admittance and the cuffs' springs oscillate at 500 Hz (measured).
  stiffness_ratio_range: [0.01, 1.0]
  damping_ratio_range: [0.5, 2.0]
  # d1, d2: Table IV's key gives them k = 10 000 N/m with no A, and every case keeps them high; halving
  # it at most keeps the arm's weight (up to 120 N on d1) within 24 mm of the movement (control.py).
  translation_stiffness_ratio_range: [0.5, 1.0]
fuzzy:
  # The joint-space fuzzy scheduler (controllers/joint_fuzzy.py): 000 Table 1 on each arm coordinate's
  # joint force qF (eq. 6) and its rate. E = 1 at force_range (N for d1, d2; N m for theta3-theta6),
  # EC = 1 at force_rate_range (N/s; N m/s). Stated assumptions: the 95th percentiles of |qF| and of
  # its step-to-step rate under Table IV case 1 on hand-to-mouth (P50M, seed 0), rounded.
  force_range: [120.0, 50.0, 4.0, 28.0, 11.0, 3.5]
  force_rate_range: [55.0, 30.0, 3.0, 12.0, 6.0, 4.0]
control:
  control_rate: 500.0          # Hz, 004 III.A
  scheduler_rate: 10.0         # Hz, one env step = 50 control ticks
  ik_gain: 0.5                 # K of 004 eq. 4; lambda_max(J J^T) >= 2 (the translations), so K < 1
  ik_tol: 1.0e-7               # m
  ik_iters_per_tick: 300       # eq. 4 iterations per tick, warm-started from the last tick
  # 004 III.C.2: the admittance output bounded to safe limits (elbow: no more than 180 deg extension,
  # i.e. theta6 >= -90 deg), theta3-theta6 in deg, then d1, d2 in m.
  demand_range_deg: [[-30.0, 90.0], [-20.0, 120.0], [-60.0, 60.0], [-90.0, 55.0]]
  demand_translation: [-0.05, 0.05]
  settle_time: 0.3             # s held at the start posture before the episode
  # The demand's speed is bounded too (loop.bounded_demand), below the watchdog's soft speed limit, so
  # that the scheduler's gain changes slew the demand instead of stopping the robots.
  demand_speed_fraction: 0.5
scene:
  timestep: 0.002              # s: one step per 500 Hz control tick
  # UR5 bases (world, m) at the patient's left, beside the arm; IK seeds found by a search over the
  # hand-to-mouth movement (tests check the movement stays reachable on the 5th-95th percentile arms).
  upper:
    base: [-0.1, 0.85, -0.3]
    seed_q: [2.153, -2.473, -2.0, 1.333, 0.99, 1.571]
  lower:
    base: [0.5, 0.85, -0.3]
    seed_q: [-2.42, -0.15, 1.64, 1.65, -0.72, 1.571]
  # The tools' fixed orientation (row-major): tool z toward the patient (-y), tool x down.
  tool_rotation: [0.0, 1.0, 0.0, 0.0, 0.0, -1.0, -1.0, 0.0, 0.0]
  orthosis:                    # JR3 67M25-class sensor (004 Table III) and the orthosis cuff on tool0
    sensor_thickness: 0.035
    sensor_mass: 0.3
    sensor_radius: 0.04
    grip_offset: 0.12          # m, flange to the orthosis centre
    handle_mass: 0.35          # the cuff
    handle_radius: 0.05
    handle_length: 0.1
    mount_stiffness: 10000.0   # (unused here: the robots are rigid, the cuff is soft)
    mount_damping_ratio: 1.0
  # The inflatable insert between robot and arm (stated assumption: a few N/mm, as a padded cuff):
  cuff_stiffness: 5000.0       # N/m per axis
  cuff_damping_ratio: 0.7
  cuff_timeconst: 0.004        # s: the connect constraint itself (2 timesteps, MuJoCo's stiffest stable)
  servo_bandwidth: 200.0       # rad/s
  servo_damping_ratio: 1.0
  joint_range_deg: [[-45.0, 120.0], [-40.0, 170.0], [-90.0, 90.0], [-95.0, 60.0]]   # theta3-theta6
  translation_range: [-0.08, 0.08]
watchdog:
  # Per orthosis, N: ISO/TS 15066 quasi-static limits for the upper arm / lower arm are 150 / 160 N,
  # transient twice these (docs/reference.md): soft at the quasi-static limit, hard below the transient.
  # (Holding Table V's passive shoulder stiffness at 60 deg of flexion takes ~130 N at the elbow.)
  soft_force: 150.0
  hard_force: 250.0
  soft_speed: [0.2, 120.0]       # demand speed: m/s (d1, d2), deg/s (theta3-theta6)
  soft_decel: [1.0, 600.0]       # soft stop deceleration limit: m/s^2, deg/s^2
  ik_residual: 0.01              # m: eq. 4 cannot fit the robots' orthosis positions (cuff slipped)
  robot_speed_fraction: 0.9      # of the UR5's joint speed limits: hard stop
patient_stop:
  duration: 2.0                  # s from the stop to the rest posture (minimum jerk)
# Arms for the replay tests (004 IV.B.4: one recording, arms of any size). Stature of the 5th
# percentile female and 95th percentile male (UK adults, Pheasant's Bodyspace: 1.51 m, 1.855 m);
# arm length (acromion to hand end) at 004 Table V's 0.770 m / 1.755 m of stature; weights stated
# assumptions. Segments split as anthropometry.py.
percentile_arms:
  P05F: {height: 1.51, weight: 50.0, arm_length: 0.663}
  P95M: {height: 1.855, weight: 98.0, arm_length: 0.814}
