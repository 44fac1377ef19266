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
    name: per
    capacity: 1000000
    alpha: 0.6
    beta_start: 0.4
    beta_end: 1.0
    priority_eps: 1.0e-06
  env:
    name: humanoid
    id: Humanoid-v5
    family: gym
    learning_starts: 1000
    max_episode_steps: null
    fast: false
    fast_id: null
    async_step: false
    kwargs: {}
    highway_config: {}
  profile:
    name: paper
    episodes: 1000
  seed: 7
run_dir: paper/humanoid/td3-per/seed_7
episodes: 1000
learning_starts: 1000
versions:
  python: 3.11.7
  torch: 2.13.0+cpu
  numpy: 2.4.6
  gymnasium: 1.4.0
  env_id: Humanoid-v5
  highway_env: 1.12.1
  mujoco: 4.0.1
provenance:
  cpu:
    model_name: AMD EPYC
    vendor: AuthenticAMD
    family: '26'
    model: '2'
    stepping: '1'
    machine: x86_64
    logical_cpus: 2
    usable_cpus: 2
    isa_flags:
    - sse4_2
    - avx
    - avx2
    - fma
    - f16c
    - avx512f
    - avx512dq
    - avx512bw
    - avx512vl
    - avx512_vnni
    - avx512_bf16
    - avx_vnni
    torch_capability: AVX512
    mkl_auto_branch: AUTO
    numba_target: znver5
  libraries:
    torch: 2.13.0+cpu
    torch_git: cf30153c4c131c8164ee7798e5022d810682e2cb
    mkl: Intel(R) oneAPI Math Kernel Library Version 2024.2-Product Build 20240605
      for Intel(R) 64 architecture applications
    mkldnn: v3.12.0
    openmp: '201511'
    parallel_backend: OpenMP
    numpy: 2.4.6
    numpy_blas: libscipy_openblas 0.3.31.188.0 (Haswell)
    numba: 0.68.1
  mkl:
    cbwr: 'OFF'
    cbwr_strict: false
    dynamic: false
  threads:
    torch: 1
    torch_interop: 2
    omp_dynamic:
    - false
    numba_layer: default
    pools:
    - user_api: openmp
      internal_api: openmp
      prefix: libgomp
      version: null
      num_threads: 1
      threading_layer: null
      architecture: null
    - user_api: blas
      internal_api: openblas
      prefix: libscipy_openblas
      version: 0.3.31.188.0
      num_threads: 2
      threading_layer: pthreads
      architecture: Haswell
  env: {}
  device:
    type: cpu
    float32_matmul_precision: highest
    deterministic_algorithms: false
  fast_paths:
    algo.fused_adam: true
    algo.batched_critics: true
    algo.manual_backward: true
    env.async_step: false
    env.fast: false
    causal.dtw_impl: numba
    causal.ticc_admm: vectorised
    replay.sum_tree: numba
  code:
    commit: 666c2cd35a2361bff95e218581d470d07f312e66
    dirty: false
    version: 0.1.0
