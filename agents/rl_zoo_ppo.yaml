# rl-zoo3's hyperparameter file for the benchmark's plain PPO baselines (issue 21): the set-up of
# agents/configs/baseline_active_ppo.yaml (hyperparameters, network, VecNormalize, 2 env workers) on the
# training population of that config, and the same set-up on the spastic patient's (v2) populations of
# baseline_{active,passive,self}_ppo_v2.yaml; each id is registered by agents/zoo.py (POPULATION_IDS).
# Train with rl-zoo3 unmodified:
#   python -m rl_zoo3.train --algo ppo --env BilateralActivePopulation-v1 --gym-packages agents.zoo \
#       --conf-file agents/rl_zoo_ppo.yaml --vec-env subproc --num-threads 1 --seed 0 --eval-freq -1
# (or --env BilateralActivePopulation-v2, BilateralPassivePopulation-v2, BilateralSelfPopulation-v2).
# tests/test_zoo.py builds rl-zoo3's model from this file beside agents/train.py's from each config and
# checks that they are the same PPO. The configs' max_train_minutes (a wall-clock stop) has no rl-zoo3
# counterpart: rl-zoo3 runs n_timesteps.
BilateralActivePopulation-v1: &baseline_ppo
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
# The spastic patient's (v2) families: the same set-up (YAML aliases of the anchor above; rl-zoo3's yaml.safe_load reads them).
BilateralActivePopulation-v2: *baseline_ppo
BilateralPassivePopulation-v2: *baseline_ppo
BilateralSelfPopulation-v2: *baseline_ppo
