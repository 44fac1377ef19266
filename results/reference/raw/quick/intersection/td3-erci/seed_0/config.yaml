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
    name: erci
    capacity: 1000000
    alpha: 0.6
    beta_start: 0.4
    beta_end: 1.0
    priority_eps: 1.0e-06
    eta: 0.5
    temperature: 1.0
    temp_capacity: 200
    importance_sampling: false
    signed_strength: false
    strength_scale: outcome_sd
    strengths: causal
  env:
    name: intersection
    id: erci/intersection-v2
    family: highway
    learning_starts: 100
    max_episode_steps: null
    fast: true
    fast_id: null
    async_step: false
    kwargs: {}
    highway_config:
      destination: o1
      observation:
        type: Kinematics
        vehicles_count: 5
        features:
        - presence
        - x
        - 'y'
        - vx
        - vy
        - long_off
        - lat_off
        - ang_off
        features_range:
          x:
          - -100
          - 100
          'y':
          - -100
          - 100
          vx:
          - -20
          - 20
          vy:
          - -20
          - 20
        absolute: true
        flatten: false
        observe_intentions: false
      action:
        type: ContinuousAction
        steering_range:
        - -1.0471975511965976
        - 1.0471975511965976
        longitudinal: true
        lateral: true
        dynamical: true
        target_speeds:
        - 0
        - 4.5
        - 9
  profile:
    name: quick
    episodes: 120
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
run_dir: quick/intersection/td3-erci/seed_0
episodes: 120
learning_starts: 100
versions:
  python: 3.11.7
  torch: 2.13.0+cpu
  numpy: 2.4.6
  gymnasium: 1.4.0
  env_id: erci/intersection-v2
  highway_env: 1.12.1
  mujoco: 4.0.1
