# The simulated patient (issue 2 section 6). Every parameter is data; episode randomness is drawn from
# the env's np_random. Arm joints in 002 Table 1 order:
#   sh_flex, sh_abd, sh_rot, elbow, pronation, wrist_flex, wrist_dev
passive:
  # 004 Table V: shoulder (theta3-5) 0.524 N m/deg = 30.0 N m/rad, 0.021 N m s/deg = 1.20 N m s/rad;
  # elbow (theta6) 0.019 N m/deg = 1.09 N m/rad, 0.004 N m s/deg = 0.229 N m s/rad. Table V gives
  # nothing for the forearm and wrist: 0.5 N m/rad and 0.05 N m s/rad assumed.
  stiffness: [30.0, 30.0, 30.0, 1.09, 0.5, 0.5, 0.5]
  damping: [1.20, 1.20, 1.20, 0.229, 0.05, 0.05, 0.05]
  # The relaxed arm's rest posture follows its own posture with this time constant (thixotropic
  # stress relaxation): a held posture stops loading the handle, a moving arm drags on it.
  relax_time: 0.03
  # Tone that holds the elbow's swivel angle about the shoulder-hand axis (002 eqs. 1-2): a 7-DoF arm
  # with its hand held is free to swing its elbow; a seated patient keeps it down (N m/rad).
  swivel_stiffness: 3.0
  # Postural tone that does not relax, about the posture the patient starts in: it keeps the swivel
  # angle (shoulder rotation), the forearm and the wrist where a seated patient holds them, which the
  # hand position alone leaves free in a 7-DoF arm (002 eqs. 1-2). Assumption (N m/rad).
  postural_stiffness: [0.0, 0.0, 0.0, 0.0, 2.0, 3.0, 3.0]
  # What the affected arm's swivel tone holds: "start", the swivel it starts with, or "transmitted", the
  # unaffected arm's swivel mirrored, as 002's bilateral mode transmits it (002 2.3), in the exercises
  # that mirror the arms (passive, active, self-cooperative; self-mimic keeps "start").
  swivel_target: start
# Joints that carry the voluntary hand force (J^T F): shoulder and elbow; the wrist is held by tone.
voluntary_joints: [0, 1, 2, 3]
neural_rate: 50.0            # Hz at which voluntary torques, spasticity and tremor are updated
reaction_delay: 0.10         # s, visuomotor feedback delay of the voluntary effort
reflex_delay: 0.04           # s, stretch-reflex latency of spasticity
voluntary:
  hand_stiffness: 800.0      # N/m, stiffness of the patient's hand-path tracking (task space)
  hand_damping: 60.0         # N s/m
  max_force: 25.0            # N, the patient's comfortable force bound (000 II.C.2)
  # Signal-dependent motor noise: force error proportional to the force (Harris & Wolpert 1998),
  # coefficient of variation and correlation time (assumption within the 5-20% reported for
  # submaximal isometric force).
  force_noise_cv: 0.15
  force_noise_time: 0.15
  # Share of that impedance that acts without the reaction delay: the muscles' intrinsic stiffness and
  # damping, which co-contraction sets and which responds at once, carries a good part of the arm's
  # endpoint impedance (Burdet et al. 2001; Mussa-Ivaldi, Hogan & Bizzi 1985); the rest is feedback.
  intrinsic_fraction: 0.5
active_intention:
  # The patient's intended hand path departs from the reference by smooth bounded pushes: raised
  # cosine bumps in the exercise plane (000 Fig. 8). Amplitude is subject-specific (drawn once per
  # subject from the range, seed-independent); timing is drawn per episode from np_random.
  amplitude_range: [0.06, 0.10]   # m
  bump_duration_range: [1.5, 3.0] # s
  bumps_per_minute: 3.0
  out_of_plane_fraction: 0.2
  # On top of the pushes the patient keeps exploring around the reference (000 II.C.2: "a comfortable
  # amount of force ... instead of passively following"): a smooth wobble in the exercise plane.
  wobble_rms: 0.006
  wobble_frequency: 0.4
sensor:
  noise_std: 0.15            # N, white noise per sample at the servo rate
  bias_std: 0.3              # N, per-episode bias after taring
  filter_cutoff: 8.0         # Hz, first-order low-pass at the servo rate
unaffected: {strength: 1.0, gravity_support: 1.0, tremor_amplitude: 0.05, tremor_frequency: 9.0,
             spasticity_gain: 0.0, spasticity_threshold: 0.5, fatigue: 0.05}   # physiological tremor only
# Brunnstrom stages 5-7 (000 Table 2) for the affected arm. Spasticity: velocity-dependent resistance
# above a threshold speed, T = -gain * (|qdot| - threshold) sign(qdot) on shoulder flexion/abduction
# and elbow (McCrea, Eng & Hodgson 2003; paper 004 ref [24]).
stages:
# The adaptive patient's (v1 ids) spasms and fatigue, per stage (the paper's patient, v0, has none):
# spasm_rate per minute and spasm_torque (N m at the elbow at the spasm's peak) of involuntary flexor
# spasms, which grow less frequent and weaker with recovery (Brunnstrom stages 5-7: synergies fade);
# fatigue = the fraction of strength lost by the exercise's end, 20-40 % in paretic muscle over
# repeated submaximal efforts against ~5-10 % in healthy muscle (Riley & Bilodeau 2002; Knorr et al.
# 2011). Stated assumptions within those reports.
  5: {strength: 0.4, gravity_support: 0.7, tremor_amplitude: 0.8, tremor_frequency: 5.0,
      spasticity_gain: 1.5, spasticity_threshold: 0.35, spasm_rate: 4.0, spasm_torque: 6.0, fatigue: 0.4}
  6: {strength: 0.7, gravity_support: 0.9, tremor_amplitude: 0.4, tremor_frequency: 6.0,
      spasticity_gain: 0.3, spasticity_threshold: 0.5, spasm_rate: 2.0, spasm_torque: 4.0, fatigue: 0.25}
  7: {strength: 1.0, gravity_support: 1.0, tremor_amplitude: 0.1, tremor_frequency: 8.0,
      spasticity_gain: 0.0, spasticity_threshold: 0.5, spasm_rate: 0.0, spasm_torque: 0.0, fatigue: 0.1}
# Subject-specific, seed-independent variation (factors drawn once per subject id): people differ in
# how stiffly they track their intention, how fast a relaxed arm settles, and how noisy their force is.
subject_variation:
  hand_stiffness_factor: [0.7, 1.3]
  relax_time_factor: [0.6, 1.6]
  force_noise_factor: [0.5, 1.5]
# ------------------------------------------------------------------ the adaptive patient (issue 11)
# What the benchmark's patient (v1 ids) does within an exercise, so that no fixed gain suits it
# throughout: the adaptive-admittance literature's situations (movement onset and stop, holds, changes
# of target; Duchaine & Gosselin 2007, Lecours et al. 2012 vary damping between moving and holding).
# Active protocol: it rests on the reference (the robot must carry the relaxed arm), then makes
# voluntary excursions off it: a minimum-jerk move (Flash & Hogan 1985) to a target at the subject's
# amplitude (active_intention.amplitude_range) x U(0.5, 1) in the exercise plane, now and then
# changed part-way (Flash & Henis 1991's double step), a hold, a minimum-jerk return. Durations are
# drawn uniformly from the ranges (s) per episode. The targets lie across the arc (toward or away from
# the shoulder in the exercise plane, and out of it by out_of_plane_fraction), in the reference's
# moving frame, never along it (measured: targets in any direction, fixed in space, carried the arm
# past the range the exercise spans to its ends and stopped 18 of 90 benchmark episodes of the best
# fixed gains and of the oracle on the range of motion). The moves peak at <= 0.125 m/s
# (1.875 x 0.1 m / 1.5 s) and the square's sides at <= 0.144 m/s, well below the watchdog's 0.25 m/s.
active_program:
  first_move: [2.0, 5.0]
  rest_duration: [2.0, 6.0]
  move_duration: [1.5, 2.5]
  hold_duration: [1.0, 3.0]
  retarget_probability: 0.3
  retarget_fraction: [0.3, 0.7]
# Self protocols: the square at the patient's own pace: each side's time = the exercise's side time x
# U(side_time_factor), each corner's pause U(corner_pause) s, and with hesitation_probability per side a
# stop of U(hesitation_duration) s part-way along it (a hesitant, paretic reach).
self_program:
  side_time_factor: [1.3, 2.0]
  corner_pause: [0.3, 1.5]
  hesitation_probability: 0.25
  hesitation_duration: [0.3, 1.0]
# Involuntary spasms of the affected arm (adaptive patient, every protocol): raised-cosine bursts of
# U(duration) s at the stage's spasm_rate, torques in the flexor synergy (Brunnstrom 1966: shoulder
# abduction, elbow and wrist flexion), per 002 angle relative to the elbow's spasm_torque.
spasm:
  duration: [1.0, 3.0]
  pattern: [0.0, 0.5, 0.0, 1.0, 0.0, 0.3, 0.0]
# ------------------------------------------------------------------ the spastic patient (v2 ids, issue 20)
# The adaptive patient's schedule (above) with the physiology of bilateral_env/spasticity.py on the
# affected arm. Sources per element; numbers that no source pins down are stated assumptions within the
# reported ranges, and every one is bounded where the patient stays stable (tests/test_spasticity.py
# runs the bounds' edges).
spastic:
  # Tonic stretch reflex threshold (Levin & Feldman 1994; Calota, Feldman & Levin 2008): the reflex
  # recruits the stretched group once its stretch x > lambda - mu v; mu (s) is the slope of the dynamic
  # threshold over stretch velocity (assumption: 0.1 s moves the catch 2 deg earlier at 20 deg/s, 9 deg
  # at 90 deg/s, as a faster Tardieu V3 stretch catches earlier than V1).
  reflex_velocity_gain: 0.1
  # Muscle mechanics: Hill's hyperbola shortening (a/F0 = 0.25, Hill 1938), a lengthening plateau of
  # 1.5 x isometric (Katz 1939: 1.5-1.8), reached at half by 0.5 rad/s; joint-level maximum shortening
  # speed 10 rad/s (assumption: elbow flexion peaks ~ 10-15 rad/s in healthy adults).
  max_shortening_speed: 10.0
  hill_curvature: 0.25
  eccentric_max: 1.5
  eccentric_speed: 0.5
  # The elbow works near 137 deg of flexion, where the flexors' torque-angle curve falls steeply toward
  # full flexion (peak near 90 deg, some 40-50 % less toward the ends of the range): 1.5 per rad of
  # elbow extension from the start (a flexor let shorten pulls less, one stretched pulls harder).
  spasm_length_gain: 1.5
  # Clonus (Modified Tardieu grade 3: fatigable, < 10 s while the stretch is held): 6 Hz (upper-limb
  # clonus 5-8 Hz), decaying with 2 s; a stretch counts as held below 0.05 rad/s (3 deg/s).
  clonus_frequency: 6.0
  clonus_decay: 2.0
  hold_speed: 0.05
  # End range: the passive moment rises exponentially toward the range's limit (Riener & Edrich 1999);
  # 30 N m/rad at the limit, some 15-75 x the 0.4-1.8 N m/rad of a relaxed elbow in mid-range
  # (Wiegner & Watts 1986), e-fold every 3 deg beyond it: the firm end feel of a contracture
  # (assumption). A robot that holds the exercise's arc past a contracture meets it.
  end_range_stiffness: 30.0
  end_range_width_deg: 3.0
  # Tone declines over repeated passive movements (Nuyens et al. 2002: the resistance of spastic knees
  # fell over 10 repetitions, most in the first): by up to 30 %, 63 % of it after 240 deg of cumulative
  # stretch (two sweeps of the flexion arc). Assumption within that report.
  tone_decline: 0.3
  tone_decline_stretch_deg: 240.0
  # Passive tone relaxes over seconds in spastic muscle (stress relaxation; the adaptive patient's 30 ms
  # makes a held arm stop loading the handle at once): 0.3 s on the affected arm (assumption; with 004
  # Table V's 30 N m/rad at the shoulder, 1 s would make the arm's tone a 30 N m s/rad brake that no
  # admittance moves at the exercise's pace).
  relax_time: 0.3
  # Slacking (Emken et al. 2007; Reinkensmeyer et al. 2007, 2009): the drive relaxes toward the error
  # the patient perceives with 4 s, and returns with 0.3 s when the error grows (assumptions: Emken's
  # forgetting factor ~0.8 per 1-2 s trial). Full drive at 25 mm: the affected arm's position sense is
  # impaired in about half of stroke survivors (Dukelow et al. 2010), so an error a healthy hand feels
  # (~10 mm, Goble 2010) goes unnoticed; 2.5 x is an assumption. (Measured: at 10 mm the self square's
  # 12-23 mm errors kept the drive at 0.97-0.99, no slacking at all; at 25 mm, 0.91-0.94 mean, 0.68 least.)
  slack_time: 4.0
  recover_time: 0.3
  slack_error_mm: 25.0
  # The square at a wider pace than the adaptive patient's [1.3, 2.0]: some sides fast (002: a fast
  # unaffected arm aggravates spasticity). 1.0 keeps the fastest side's peak (1.875 x 0.15 m / 1.5 s =
  # 0.19 m/s) under the watchdog's 0.25 m/s with room for the arm's own disturbances (the config's bound).
  side_time_factor: [1.0, 2.0]
  # The watchdog guards the affected arm's own range (a therapist sets a rehabilitation robot's range to
  # the patient's measured one): a robot that drags the shoulder 8 deg past its end range is stopped
  # (bilateral_env/spasticity.range_violation), whatever its gains.
  rom_guard_deg: 8.0
  # Per Brunnstrom stage (the affected arm): reflex stiffness and strength of the stretched groups
  # (shoulder, elbow; reflex torques of several N m at the elbow in spastic stroke, McPherson et al.
  # 2018), the catch as a fraction of the exercise's span of stretch (inside the arc below 1), the elbow's
  # threshold (extension from the start), the first clonic beat, where the range ends as a fraction of
  # the exercise's span (below 1: a contracture cuts the arc's last part off; a fraction, not degrees,
  # so the self square's 25 deg arc loses the share the 115 deg flexion arc does, not most of itself),
  # and the least drive slacking leaves.
  stages:
    5: {reflex_stiffness: [10.0, 6.0], reflex_max_torque: [10.0, 4.0], catch_fraction: 0.5,
        elbow_threshold_deg: 10.0, clonus_torque: 1.5, end_range_fraction: 0.8, slack_floor: 0.3}
    6: {reflex_stiffness: [6.0, 3.0], reflex_max_torque: [6.0, 2.5], catch_fraction: 0.6,
        elbow_threshold_deg: 20.0, clonus_torque: 0.0, end_range_fraction: 0.92, slack_floor: 0.4}
    7: {reflex_stiffness: [2.0, 1.0], reflex_max_torque: [2.0, 1.0], catch_fraction: 0.9,
        elbow_threshold_deg: 30.0, clonus_torque: 0.0, end_range_fraction: 1.1, slack_floor: 0.5}
  # Subjects differ (factors and offsets drawn once per subject id): the catch's angle, the reflex's
  # stiffness, and the range's end (deg added to the stage's margin).
  subject_variation: {catch_factor: [0.8, 1.2], reflex_factor: [0.7, 1.3], end_range_factor: [0.95, 1.05]}
