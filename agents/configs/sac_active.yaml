# SAC gain scheduler for the active protocol family (the PPO config's population and evaluation).
# One gradient step of 256 per vectorised step (2 transitions) makes SAC ~2.6x slower than PPO:
# measured 99 steps/s (8192-step run, 2 cores shared with other jobs; PPO gave 260 there). Budget
# 131072 steps: ~22 min at that speed; max_train_minutes stops it at 27 min regardless.
algorithm: sac
env_ids: [BilateralActive-v0, BilateralActiveAbduction-v0]
total_timesteps: 131072
seed: 0
n_envs: 2
net_arch: [128, 128]
normalize_obs: true
normalize_reward: false      # SAC's entropy term is scaled against the raw reward
checkpoint_every: 16384      # replay buffer included (about 50 MB)
curve_every: 8192              # learning-curve row (about 8-15 finished episodes each)
torch_threads: 1               # small MLP: more threads only contend with the two env workers
max_train_minutes: 27.0
residual: false
residual_scale: 0.5
sac:
  learning_rate: 3.0e-4
  buffer_size: 131072          # the whole run
  learning_starts: 2048
  batch_size: 256
  tau: 0.005
  gamma: 0.98
  train_freq: 1                # per env: one update every vectorised step (2 transitions)
  gradient_steps: 1
  ent_coef_init: 0.05
  learn_ent_coef: true
  log_std_init: -1.0
population:
  subjects: [S1, S2, S3, S4, S5, S6, S7]   # 000 Table 3; S8-S10 held out
  stages: [5, 6, 7]
  reaction_delay: [0.06, 0.16]             # s, about configs/patient.yaml reaction_delay
  max_force_scale: [0.7, 1.3]              # x configs/patient.yaml voluntary.max_force
  noise_std_scale: [0.5, 2.0]              # x configs/patient.yaml sensor.noise_std
evaluation:
  enabled: true
  subjects: [S8, S9, S10]
  stages: [6]
  seeds: [1000]
  out_of_range: true
  max_steps: null
