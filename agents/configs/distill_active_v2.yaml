# Teacher-student distillation on the spastic patient (issue 21 on issue 20's v2 ids): the active family's
# privileged v2 oracle (references_v2.yaml) teaches an observation-only student by DAgger
# (agents/distill.py), as distill_active_bias.yaml does on v1: the same budget, window and network, and
# each training episode draws a sensor bias offset of U(-3, 3) N per axis (the 5 N shift of
# `bilateral-bench shift` stays outside it). Seeds: --set seed=N.
family: active
patient: v2
teacher: oracle
observation: v1
frames: 16
keep_gains: false              # the student's own gains would give the teacher's state away (issue 21)
seed: 0
n_envs: 1
iterations: 20
steps_per_iteration: 4096
beta_decay: 0.5                # teacher share 1, 0.5, 0.25, ... (Ross et al. 2011: beta_i = p^i)
epochs: 4
max_updates_per_iteration: 128  # minibatches of 256 from the whole aggregate, at most: 8 passes' worth of one
                               # iteration's 4096 steps. Uncapped (4 epochs over the aggregate, 13,440 updates)
                               # the fit took 31 % of an active run; capped, active seed 0 scored 0.999 against
                               # 0.979 on the held-out design (issue 21, item 4)
batch_size: 256
learning_rate: 1.0e-3
net_arch: [256, 256]
log_std_init: -2.0
torch_threads: 1
max_train_minutes: 18.0        # the 20-minute budget (issue 21, item 4) on the 2-core machine
throughput_steps: 2048
max_episode_steps: null
population:
  subjects: [S1, S2, S3, S4, S5, S6, S7]   # 000 Table 3; S8-S10 held out
  stages: [5, 6, 7]
  reaction_delay: [0.06, 0.16]
  max_force_scale: [0.7, 1.3]
  noise_std_scale: [0.5, 2.0]
  sensor_bias: 3.0
