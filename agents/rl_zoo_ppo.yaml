# rl-zoo3's hyperparameter file for the benchmark's plain PPO baseline (issue 21): the set-up of
# bilateral_env/configs/agents/baseline_active_ppo.yaml (hyperparameters, network, VecNormalize, 2 env
# workers) on the training population of that config, registered by agents/zoo.py. Train with rl-zoo3
# unmodified:
#   python -m rl_zoo3.train --algo ppo --env BilateralActivePopulation-v1 --gym-packages agents.zoo \
#       --conf-file agents/rl_zoo_ppo.yaml --vec-env subproc --num-threads 1 --seed 0 --eval-freq -1
# tests/test_zoo.py builds rl-zoo3's model from this file beside agents/train.py's from the config and
# checks that they are the same PPO.
BilateralActivePopulation-v1:
  n_envs: 2
  n_timesteps: 368640
  policy: MlpPolicy
  normalize: "dict(norm_obs=True, norm_reward=True)"   # rl-zoo3 adds the algorithm's gamma, as train.py does
  learning_rate: 3.0e-4
  n_steps: 1024
  batch_size: 256
  n_epochs: 10
  gamma: 0.98
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-1.0)"
