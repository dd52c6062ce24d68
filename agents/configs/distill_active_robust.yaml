# distill_active_bias.yaml with wider randomisation (issue 21, item 7). The bias student (U(-3, 3) N per
# axis) still stops in 5 of 27 shifted episodes under a 5 N vertical bias and in 1 of 27 under a 0.3 s
# reaction delay, where fuzzy stops in none (docs/results/shift_bias_v1). Domain randomisation (Tobin et
# al. 2017; Peng et al. 2018) over the range a deployed robot meets: a bias of U(-6, 6) N per axis (a
# tared sensor's drift over a session plus an uncompensated handle of ~0.5 kg) and a reaction delay of
# U(0.06, 0.35) s (slowed reactions after stroke reach 0.3-0.4 s). Both shifts of `bilateral-bench shift`
# then lie inside the training ranges; the arm lengths and the strongest spasticity stay outside them.
family: active
teacher: oracle
observation: v1
frames: 16
keep_gains: false
seed: 0
n_envs: 1
iterations: 20
steps_per_iteration: 4096
beta_decay: 0.5
epochs: 4
max_updates_per_iteration: null
batch_size: 256
learning_rate: 1.0e-3
net_arch: [256, 256]
log_std_init: -2.0
torch_threads: 1
max_train_minutes: 18.0         # the 20-minute budget on the loaded 2-core machine
throughput_steps: 2048
max_episode_steps: null
population:
  subjects: [S1, S2, S3, S4, S5, S6, S7]
  stages: [5, 6, 7]
  reaction_delay: [0.06, 0.35]             # s
  max_force_scale: [0.7, 1.3]
  noise_std_scale: [0.5, 2.0]
  sensor_bias: 6.0                         # N per axis, U(-6, 6) per episode
