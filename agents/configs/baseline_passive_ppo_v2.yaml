# Issue 21's plain RL baselines on the spastic patient (v2 ids, issue 20), under the budget of the distilled
# student plus its fine-tuning (20 minutes of wall time per run on these 2 cores): training stops at
# 18 min (max_train_minutes), the held-out evaluation takes the rest. ppo_active.yaml's hyperparameters.
# PPO from scratch, observation v1 (no history).
algorithm: ppo
env_ids: [BilateralPassive-v2, BilateralPassiveAbduction-v2]
total_timesteps: 368640       # 180 rollouts; max_train_minutes stops it earlier
seed: 0
n_envs: 2
net_arch: [64, 64]
normalize_obs: true
normalize_reward: true
checkpoint_every: 40960        # 20 rollouts
curve_every: 8192              # learning-curve row (about 8-15 finished episodes each)
torch_threads: 1               # small MLP: more threads only contend with the two env workers
max_train_minutes: 18.0
throughput_steps: 2048         # after training: a fresh VecEnv stepped by the policy, no learning (issue 21 item 4)
residual: false
residual_scale: 0.5
ppo:
  learning_rate: 3.0e-4
  n_steps: 1024                # per env: 102 s simulated, about one flexion episode
  batch_size: 256
  n_epochs: 10
  gamma: 0.98                  # horizon ~5 s at 10 Hz, the length of a push (000 Fig. 8)
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  log_std_init: -1.0           # start near the mean action (nominal gains), std 0.37
population:
  subjects: [S1, S2, S3, S4, S5, S6, S7]   # 000 Table 3; S8-S10 held out
  stages: [5, 6, 7]
  reaction_delay: [0.06, 0.16]             # s, about configs/patient.yaml reaction_delay
  max_force_scale: [0.7, 1.3]              # x configs/patient.yaml voluntary.max_force
  noise_std_scale: [0.5, 2.0]              # x configs/patient.yaml sensor.noise_std
  sensor_bias: 3.0                         # N per axis, as the v2 students' (distill_passive_v2.yaml)
evaluation:
  enabled: true
  subjects: [S8, S9, S10]
  stages: [6]
  seeds: [1000]
  out_of_range: true
  max_steps: null
