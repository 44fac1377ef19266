hydra:
  run:
    dir: ${results_dir}/${profile.name}/${env.name}/${algo.name}-${buffer.name}/seed_${seed}
  sweep:
    dir: /tmp/sweep_new/multirun
    subdir: ${profile.name}/${env.name}/${algo.name}-${buffer.name}/seed_${seed}
  launcher:
    _target_: hydra_plugins.hydra_joblib_launcher.joblib_launcher.JoblibLauncher
    n_jobs: 2
    backend: null
    prefer: processes
    require: null
    verbose: 0
    timeout: null
    pre_dispatch: 2*n_jobs
    batch_size: auto
    temp_folder: null
    max_nbytes: null
    mmap_mode: r
  sweeper:
    _target_: hydra._internal.core_plugins.basic_sweeper.BasicSweeper
    max_batch_size: null
    params:
      env: highway,intersection,racetrack,reacher,humanoid
      algo: ddpg,td3
      buffer: uniform,erci,per,perci
      seed: 0,1
  help:
    app_name: ${hydra.job.name}
    header: '${hydra.help.app_name} is powered by Hydra.

      '
    footer: 'Powered by Hydra (https://hydra.cc)

      Use --hydra-help to view Hydra specific help

      '
    template: '${hydra.help.header}

      == Configuration groups ==

      Compose your configuration from those groups (group=option)


      $APP_CONFIG_GROUPS


      == Config ==

      Override anything in the config (foo.bar=value)


      $CONFIG


      ${hydra.help.footer}

      '
  hydra_help:
    template: 'Hydra (${hydra.runtime.version})

      See https://hydra.cc for more info.


      == Flags ==

      $FLAGS_HELP


      == Configuration groups ==

      Compose your configuration from those groups (For example, append hydra/job_logging=disabled
      to command line)


      $HYDRA_CONFIG_GROUPS


      Use ''--cfg hydra'' to Show the Hydra config.

      '
    hydra_help: ???
  hydra_logging:
    version: 1
    formatters:
      simple:
        format: '[%(asctime)s][HYDRA] %(message)s'
    handlers:
      console:
        class: logging.StreamHandler
        formatter: simple
        stream: ext://sys.stdout
    root:
      level: INFO
      handlers:
      - console
    loggers:
      logging_example:
        level: DEBUG
    disable_existing_loggers: false
  job_logging:
    version: 1
    formatters:
      simple:
        format: '[%(asctime)s][%(name)s][%(levelname)s] - %(message)s'
    handlers:
      console:
        class: logging.StreamHandler
        formatter: simple
        stream: ext://sys.stdout
      file:
        class: logging.FileHandler
        formatter: simple
        filename: ${hydra.runtime.output_dir}/${hydra.job.name}.log
    root:
      level: INFO
      handlers:
      - console
      - file
    disable_existing_loggers: false
  env: {}
  mode: MULTIRUN
  searchpath: []
  callbacks: {}
  output_subdir: .hydra
  overrides:
    hydra:
    - hydra/launcher=joblib
    - hydra.launcher.n_jobs=2
    - hydra.sweep.dir=/tmp/sweep_new/multirun
    - hydra.mode=MULTIRUN
    task:
    - +experiment=table1
    - profile=quick
    - seed=0,1
    - results_dir=/tmp/sweep_new/raw
  job:
    name: train
    chdir: false
    override_dirname: +experiment=table1,profile=quick,results_dir=/tmp/sweep_new/raw,seed=0,1
    id: ???
    num: ???
    config_name: config
    env_set: {}
    env_copy: []
    config:
      override_dirname:
        kv_sep: '='
        item_sep: ','
        exclude_keys: []
  runtime:
    version: 1.3.8
    version_base: '1.3'
    cwd: /work/main
    config_sources:
    - path: hydra.conf
      schema: pkg
      provider: hydra
    - path: /work/main/conf
      schema: file
      provider: main
    - path: ''
      schema: structured
      provider: schema
    output_dir: ???
    choices:
      experiment: table1
      profile: quick
      causal: default
      env: reacher
      buffer: uniform
      algo: td3
      profile_env: quick_reacher
      hydra/env: default
      hydra/callbacks: null
      hydra/job_logging: default
      hydra/hydra_logging: default
      hydra/hydra_help: default
      hydra/help: default
      hydra/sweeper: basic
      hydra/launcher: joblib
      hydra/output: default
  verbose: false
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
profile:
  name: quick
  episodes: 150
  seeds:
  - 0
  - 1
  checkpoint_every: 10
seed: 0
device: auto
torch_threads: 1
results_dir: /tmp/sweep_new/raw
run_dir: null
logging:
  progress_bar: false
  wandb: false
  wandb_project: erci
  wandb_mode: offline
