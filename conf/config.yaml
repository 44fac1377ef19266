# Top-level config of `python -m erci.train`. Groups mirror the modules they configure:
# algo/ -> erci/agents, buffer/ -> erci/replay, env/ -> erci/envs, causal/ -> erci/causal,
# profile/ -> the run's budget. Every value is checked against erci/config.py.
defaults:
  # the schema (erci.config.RunConfig): type-checks every group option and override
  - erci_schema
  - algo: td3
  - buffer: uniform
  - env: reacher
  - causal: default
  - profile: quick
  # per-(profile, environment) budgets, e.g. profile_env/quick_racetrack.yaml
  - optional profile_env: ${profile}_${env}
  - _self_
  # `--help`: the groups, the keys users change and the docs (conf/hydra/help/erci.yaml)
  - override hydra/help: erci

seed: 0
device: auto          # auto | cpu | cuda | cuda:N
# One torch thread unless asked (0 = torch's default, every core): the updates' matmuls are
# small, so more threads gain little on an idle machine and lose a lot on a busy one (TD3 on
# Pendulum, 10 episodes, 1,000 updates, beside a 2-job sweep on 2 cores: 13 s at 1 thread,
# 111 s at 0). 1 also keeps a run's bits independent of the core count
# (docs/reproducibility.md); the sweeps use 1 per job as well.
torch_threads: 1
results_dir: results/raw
run_dir: null         # default: <results_dir>/<profile>/<env>/<algo>-<buffer>/seed_<seed>
overwrite: false      # true: delete this run's results (finished or not) and train it again

logging:
  progress_bar: true
  wandb: false
  wandb_project: erci
  wandb_mode: offline  # offline works with no network; `wandb sync` later

# Hydra's own files (its composed config, overrides, log; a sweep's multirun.yaml) go under
# <results_dir>/.hydra/, one directory per cell, never into the run directory: Hydra writes
# them before erci.config validates the command, and a rejected command must leave a run
# directory (e.g. a committed reference cell) untouched. erci.train creates the run
# directory itself once the config is valid and the run's lock is held.
hydra:
  run:
    dir: ${results_dir}/.hydra/${profile.name}/${env.name}/${algo.name}-${hydra:runtime.choices.buffer}/seed_${seed}
  sweep:
    dir: ${results_dir}/.hydra
    subdir: ${profile.name}/${env.name}/${algo.name}-${hydra:runtime.choices.buffer}/seed_${seed}
  output_subdir: .
  callbacks:
    # first: notes what exists where Hydra writes, before it writes, so that a refused command
    # removes what it created (erci.sweep.hydra_job.HydraFilesBefore; docs/runs.md)
    hydra_files_before:
      _target_: erci.sweep.hydra_job.HydraFilesBefore
    # a sweep logs cells finished / total, running and an ETA at each cell's end (erci/sweep/progress.py)
    sweep_progress:
      _target_: erci.sweep.progress.SweepProgress
  job:
    chdir: false
