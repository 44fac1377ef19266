# Top-level config of `python -m erci.train`. Groups mirror the modules they configure:
# algo/ -> erci/agents, buffer/ -> erci/replay, env/ -> erci/envs, causal/ -> erci/causal,
# profile/ -> the run's budget. Every value is checked against erci/config.py.
defaults:
  - algo: td3
  - buffer: uniform
  - env: reacher
  - causal: default
  - profile: quick
  # per-(profile, environment) budgets, e.g. profile_env/quick_racetrack.yaml
  - optional profile_env: ${profile}_${env}
  - _self_

seed: 0
device: auto          # auto | cpu | cuda | cuda:N
torch_threads: 0      # 0 = torch's default (all cores); the Table 1 sweep uses 1 per parallel job
results_dir: results/raw
run_dir: null         # default: <results_dir>/<profile>/<env>/<algo>-<buffer>/seed_<seed>

logging:
  progress_bar: true
  wandb: false
  wandb_project: erci
  wandb_mode: offline  # offline works with no network; `wandb sync` later

hydra:
  run:
    dir: ${results_dir}/${profile.name}/${env.name}/${algo.name}-${buffer.name}/seed_${seed}
  sweep:
    dir: ${results_dir}
    subdir: ${profile.name}/${env.name}/${algo.name}-${buffer.name}/seed_${seed}
  job:
    chdir: false
