# distill_active.yaml with the sensors' bias randomised (issue 21, item 7): the students of
# distill_active.yaml stop in 14-16 of 27 shifted episodes under a 5 N bias (docs/results/shift_active_v1)
# where the oracle, which reads no sensor, stops in 1; here each episode draws a bias offset of U(-3, 3) N
# per axis on both sensors (agents/population.py), so the 5 N vertical shift stays outside the range.
#
# Teacher-student distillation for the active family (issue 21, item 2): the privileged oracle teaches
# an observation-only student by DAgger (agents/distill.py). Budget: 20 iterations x 4096 steps = 81920
# env steps, about 8-10 min on one core here (max_train_minutes stops it between iterations).
family: active
teacher: oracle
observation: v1
frames: 16                     # the probe's best window (gradient boosting, 16 steps: 0.63-0.65)
keep_gains: false              # the student's own gains would give the teacher's state away (issue 21)
seed: 0
n_envs: 1
iterations: 20
steps_per_iteration: 4096      # about 5 episodes (560 or 1040 steps each)
beta_decay: 0.5                # teacher share 1, 0.5, 0.25, ... (Ross et al. 2011: beta_i = p^i)
epochs: 4                      # over everything aggregated so far, each iteration
max_updates_per_iteration: null   # no cap: the fit's cost grows with the aggregate
batch_size: 256
learning_rate: 1.0e-3
net_arch: [256, 256]
log_std_init: -2.0             # std 0.14 about the distilled mean, should PPO fine-tune it
torch_threads: 1               # two cores shared: one thread
max_train_minutes: 18.0         # the 20-minute budget on the loaded 2-core machine
throughput_steps: 2048         # the VecEnv stepped by the teacher alone, for the steps/s ratio
max_episode_steps: null
population:
  subjects: [S1, S2, S3, S4, S5, S6, S7]   # 000 Table 3; S8-S10 held out
  stages: [5, 6, 7]
  reaction_delay: [0.06, 0.16]             # s, as ppo_active_residual.yaml
  max_force_scale: [0.7, 1.3]
  noise_std_scale: [0.5, 2.0]
  sensor_bias: 3.0                         # N per axis, U(-3, 3) per episode
