# The watchdog (issue 2 section 8; docs/reference.md "Safety limits"). Any violation in any physics
# substep is a protective stop: the episode terminates with the reason in info["safety_stop"].
force_limit: 140.0            # N, ISO/TS 15066 Annex A quasi-static limit for hands and fingers
handle_speed_limit: 0.25      # m/s: the 250 mm/s reduced speed of ISO 10218-1 collaborative operation
# Workspace: each hand stays between min_hand_distance from its shoulder and max_reach_fraction of
# that arm's full reach (shoulder to grip, arm straight): the robot must never pull the arm straight
# or push the hand into the shoulder.
min_hand_distance: 0.12
max_reach_fraction: 0.92
joint_margin: 0.02            # rad kept from the URDF joint limits of the robots
# The affected arm's own range of motion is smaller (000 introduction): its joints must stay within
# this fraction of the anatomical ranges (scene.ARM_RANGES_DEG), measured from the range's centre.
affected_rom_fraction: 0.95
# Joints whose range the watchdog guards (indices into sh_flex, sh_abd, sh_rot, elbow, pronation,
# wrist_flex, wrist_dev): the shoulder, which the exercises move. The elbow works near 137 deg of its
# 150 deg throughout (the 0.27 m arc of the 565 mm path) and, like the forearm and wrist, is held by
# its anatomical limit (a MuJoCo joint limit), which the strap can load but not break.
rom_joints: [0, 1, 2]
stop_on_mujoco_warning: true
