# Universal Robots CB-series arms of paper 000 (UR10 master, UR5 slave by default; roles swappable).
# Limits: docs/reference.md (ros-industrial universal_robot physical_parameters / UR datasheets). Where the
# example-robot-data URDF differs (UR10: 2.16 rad/s on base and shoulder, 54 Nm on the wrists) we use
# the datasheet figures below; tests hold this file to them.
ur5:
  urdf: ur5_robot.urdf
  reach: 0.85                      # m, paper 000 section II.A
  joint_speed_limit: [3.14159, 3.14159, 3.14159, 3.14159, 3.14159, 3.14159]   # 180 deg/s
  joint_torque_limit: [150.0, 150.0, 150.0, 28.0, 28.0, 28.0]                  # N m
  # Reflected motor/gearbox inertia (kg m^2). Not published by UR: assumption of the order of a
  # harmonic-drive joint of this size; it also keeps the 2 ms servo well conditioned.
  armature: [0.4, 0.4, 0.2, 0.05, 0.05, 0.05]
  # Base position relative to the shoulder it serves: forward, outward, up (m). Chosen so every
  # exercise point lies within ~85% of the reach (tests check IK reachability of all exercises).
  base_offset: [0.72, 0.0, -0.30]
  # IK seed near the exercises' start (elbow up, wrist toward the patient); found by IK, see tests
  home_q: [-0.27, -0.68, 2.08, 1.74, -1.30, -1.57]
ur10:
  urdf: ur10_robot.urdf
  reach: 1.30
  joint_speed_limit: [2.0944, 2.0944, 3.14159, 3.14159, 3.14159, 3.14159]     # 120,120,180,180,180,180 deg/s
  joint_torque_limit: [330.0, 330.0, 150.0, 56.0, 56.0, 56.0]
  armature: [0.8, 0.8, 0.4, 0.08, 0.08, 0.08]
  base_offset: [0.95, 0.0, -0.30]
  home_q: [-0.26, -0.67, 2.01, 1.80, -1.31, -1.57]
# Six-axis sensor (SRI M3713C/M3715C class, paper 000) and handle bar; handle about 0.2 kg (issue 2).
handle:
  sensor_thickness: 0.035
  sensor_mass: 0.26
  sensor_radius: 0.04
  grip_offset: 0.09      # m from the flange along tool0 z to the grip centre
  handle_mass: 0.2
  handle_radius: 0.016
  handle_length: 0.12
  # The arm's structural compliance lumped at the handle (scene._add_compliance): UR-class cobots give
  # a few N/mm at the tool. A stated assumption, calibrated against 000 Tables 6-7's master errors.
  mount_stiffness: 10000.0
  mount_damping_ratio: 1.0
