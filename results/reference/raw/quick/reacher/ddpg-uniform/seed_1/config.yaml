config:
  algo:
    name: ddpg
    hidden_sizes:
    - 256
    - 256
    actor_lr: 0.0003
    critic_lr: 0.0003
    gamma: 0.99
    tau: 0.005
    batch_size: 256
    exploration_noise: 0.1
    n_critics: 1
    policy_delay: 1
    target_noise: 0.0
    target_noise_clip: 0.5
    gradient_steps: 1
    td_priority: max
    batched_critics: true
    fused_adam: true
  buffer:
    name: uniform
    capacity: 1000000
    alpha: 0.6
    beta_start: 0.4
    beta_end: 1.0
    priority_eps: 1.0e-06
    eta: 0.5
    temperature: 1.0
    temp_capacity: 1500
    importance_sampling: false
    signed_strength: false
  env:
    name: reacher
    id: Reacher-v5
    family: gym
    learning_starts: 1000
    max_episode_steps: null
    fast: true
    fast_id: null
    async_step: false
    kwargs: {}
    highway_config: {}
  profile:
    name: quick
    episodes: 150
  causal:
    ticc_window: 1
    ticc_clusters: 4
    ticc_sparsity: 0.11
    ticc_switch_cost: 2.0
    ticc_max_iter: 100
    ticc_admm: vectorised
    n_tscf: 6
    dtw_max_iter: 10
    dtw_max_fit: 200
    dtw_radius: null
    dtw_impl: numba
    alpha: 0.05
    penalty_discount: 1.0
    min_episodes: 10
  seed: 1
run_dir: quick/reacher/ddpg-uniform/seed_1
episodes: 150
learning_starts: 1000
versions:
  python: 3.11.7
  torch: 2.13.0+cpu
  numpy: 2.4.6
  gymnasium: 1.4.0
  env_id: Reacher-v5
  highway_env: 1.12.1
  mujoco: 4.0.1
