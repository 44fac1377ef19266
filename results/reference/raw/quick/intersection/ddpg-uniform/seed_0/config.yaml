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
  seed: 0
run_dir: quick/intersection/ddpg-uniform/seed_0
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
