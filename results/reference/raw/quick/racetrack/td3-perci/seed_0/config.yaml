config:
  algo:
    name: td3
    hidden_sizes:
    - 256
    - 256
    actor_lr: 0.0003
    critic_lr: 0.0003
    gamma: 0.99
    tau: 0.005
    batch_size: 256
    exploration_noise: 0.1
    n_critics: 2
    policy_delay: 2
    target_noise: 0.2
    target_noise_clip: 0.5
    gradient_steps: 1
    td_priority: max
    batched_critics: true
    fused_adam: true
  buffer:
    name: perci
    capacity: 1000000
    alpha: 0.6
    beta_start: 0.4
    beta_end: 1.0
    priority_eps: 1.0e-06
    eta: 0.5
    temperature: 1.0
    temp_capacity: 400
    importance_sampling: false
    signed_strength: false
    strength_scale: outcome_sd
    strengths: causal
  env:
    name: racetrack
    id: racetrack-v1
    family: highway
    learning_starts: 150
    max_episode_steps: 100
    fast: true
    fast_id: null
    async_step: false
    kwargs: {}
    highway_config:
      action:
        type: ContinuousAction
        longitudinal: false
        lateral: true
        target_speeds:
        - 0
        - 5
        - 10
  profile:
    name: quick
    episodes: 60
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
  seed: 0
run_dir: quick/racetrack/td3-perci/seed_0
episodes: 60
learning_starts: 150
versions:
  python: 3.11.7
  torch: 2.13.0+cpu
  numpy: 2.4.6
  gymnasium: 1.4.0
  env_id: racetrack-v1
  highway_env: 1.12.1
  mujoco: 4.0.1
