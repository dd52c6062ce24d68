# RL on top of the spastic patient's distilled student (issue 21, item 3, on issue 20's v2 ids): PPO
# fine-tunes models/distill_spastic_active_seed0 (distill_active_v2.yaml's DAgger from the v2 active
# oracle) on the same training population (its sensor bias included), so that it can pass its teacher
# where the teacher's table is coarse: the oracle and its students are stopped by the range guard at the
# stage-5 contracture, which nominal gains never meet. finetune_active.yaml's set-up otherwise (the
# student's window, critic warm-up, small step and clip). Budget: issue 21's 20 minutes per run,
# distillation and fine-tuning together: the student took 311 s (its metadata.json), this run stops at
# 12 min of training, leaving the held-out evaluation's 1-2 min.
algorithm: ppo
env_ids: [BilateralActive-v2, BilateralActiveAbduction-v2]
init_from: models/distill_spastic_active_seed0/model.zip
critic_warmup_steps: 16384     # 8 rollouts: the value function fitted before the actor moves
total_timesteps: 163840        # 80 rollouts of 2 envs x 1024 steps; max_train_minutes stops it earlier
seed: 0
n_envs: 2
net_arch: [256, 256]           # the student's
normalize_obs: false           # the student's own normalisation, part of the policy it starts from
normalize_reward: true
checkpoint_every: 16384        # 8 rollouts
curve_every: 8192
torch_threads: 1
max_train_minutes: 12.0
throughput_steps: 2048         # after training: a fresh VecEnv stepped by the policy, no learning (issue 21 item 4)
residual: false
residual_scale: 0.5
ppo:
  learning_rate: 1.0e-4        # a third of ppo_active's: fine-tuning, not learning from scratch
  n_steps: 1024
  batch_size: 256
  n_epochs: 5
  gamma: 0.98
  gae_lambda: 0.95
  clip_range: 0.1              # half of ppo_active's: each update stays near the student
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  log_std_init: -2.0           # unused: the student's log-std (std 0.14) is copied in
population:
  subjects: [S1, S2, S3, S4, S5, S6, S7]   # the student's training population
  stages: [5, 6, 7]
  reaction_delay: [0.06, 0.16]
  max_force_scale: [0.7, 1.3]
  noise_std_scale: [0.5, 2.0]
  sensor_bias: 3.0                         # the student's (distill_active_v2.yaml)
evaluation:
  enabled: true
  subjects: [S8, S9, S10]
  stages: [6]
  seeds: [1000]
  out_of_range: true
  max_steps: null
