# `python -m erci.train --help` (also `erci-train --help`): what a user chooses, with one line
# each, instead of Hydra's dump of the composed config (that is `--cfg job`). Selected in
# conf/config.yaml's defaults (override hydra/help: erci). The ${...} values are the composed
# config's, so `erci-train buffer=erci --help` shows buffer=erci under "now".
# tests/test_cli.py checks that every option of the groups below is named here and every key
# named here exists. Hydra fills $APP_CONFIG_GROUPS, $FLAGS_HELP, $CONFIG in the template (a
# literal dollar sign would be $$).
app_name: erci-train
template: |
  erci-train (or python -m erci.train): train one DDPG or TD3 run of the ERCI reproduction, or
  a sweep of runs with -m. A run goes to <results_dir>/<profile>/<env>/<algo>-<buffer>/seed_<n>/;
  the same command again resumes it from its last checkpoint, or does nothing if it is finished.
  A bad value is refused, naming its key, before anything is written.

    erci-train algo=td3 buffer=erci env=pendulum profile=demo   ERCI, 60 episodes (make demo)
    erci-train env=reacher buffer=per seed=1                     TD3 with PER on Reacher
    erci-train -m +experiment=table1 profile=quick               the paper's Table 1 grid, 80 runs

  == Config groups: group=option ==
  now: algo=${hydra:runtime.choices.algo} buffer=${hydra:runtime.choices.buffer} env=${hydra:runtime.choices.env} causal=${hydra:runtime.choices.causal} profile=${hydra:runtime.choices.profile}
  algo     td3            TD3: twin critics, target smoothing, delayed actor (default)
           ddpg           DDPG: TD3 with one critic, no smoothing, no delay
  buffer   uniform        classic experience replay, uniform draws (default)
           per            prioritised experience replay (TD errors)
           erci           ERCI: replay weights from the causal module's strengths
           perci          PERCI: PER's TD priorities mixed with ERCI's causal weights
           erci_placebo   control: ERCI with its strengths deranged across the TSCFs
           erci_flat      control: ERCI's sampler with every strength 0 (equal weights)
           erci_text      ERCI read as closely to the paper's text as it allows
           perci_text     PERCI read the same way; both: docs/causal.md, "Readings"
  env      reacher        MuJoCo Reacher-v5 (default)
           humanoid       MuJoCo Humanoid-v5
           highway        highway-env highway-v0 (highway-fast-v0 with env.fast=true)
           intersection   highway-env intersection-v2
           racetrack      highway-env racetrack-v1
           pendulum       Pendulum-v1: seconds per run, no extra dependency
  causal   default        the causal module: TICC, DTW k-means, GFCI (erci and perci only)
  profile  quick          reduced budgets for a 2-core laptop (default)
           smoke          2 episodes, for tests
           demo           60 episodes with 4 causal refreshes, for env=pendulum
           paper          the paper's protocol: 1000 episodes, seeds 0-4
  +experiment=table1      the paper's grid: 5 environments x 2 algorithms x 4 buffers
  profile_env/<profile>_<env>.yaml is added by itself where it exists (per-environment budgets).

  == Keys users change: key=value (now: the value this command would use) ==
  seed=N                      the run's seed; now ${seed}
  device=D                    auto (a GPU if torch sees one), cpu, cuda, cuda:N; now ${device}
  results_dir=DIR             where runs go (Hydra's own files: DIR/.hydra/); now ${results_dir}
  run_dir=DIR                 one run's directory instead of the layout above
  overwrite=true              delete this run's results and train it again
  torch_threads=N             torch's threads, 0: torch's default (every core); now ${torch_threads}
  profile.episodes=N          the episode budget; now ${profile.episodes}
  env.learning_starts=N       random steps before the first update; now ${env.learning_starts}
  env.max_episode_steps=N     cut every episode after N steps
  algo.batch_size=N           the update's batch; now ${algo.batch_size}
  algo.gamma=X                the discount; now ${algo.gamma}
  algo.actor_lr=X             also algo.critic_lr: Adam's step sizes; now ${algo.actor_lr}, ${algo.critic_lr}
  buffer.capacity=N           the replay buffer's size; now ${buffer.capacity}
  buffer.temp_capacity=N      erci/perci: a causal refresh every N transitions; now ${buffer.temp_capacity}
  buffer.eta=X                erci/perci: the scale of the causal share of draws; now ${buffer.eta}
  causal.n_tscf=N             causal factors (TSCFs) per refresh; now ${causal.n_tscf}
  logging.progress_bar=false  no progress bar
  logging.wandb=true          log to Weights & Biases (offline; needs the wandb extra)
  Every key and its value: erci-train [overrides] --cfg job

  == Sweeps: -m (--multirun) ==
  Comma lists make a grid, one run per cell:  erci-train -m algo=ddpg,td3 buffer=uniform,erci
  Finished cells are skipped and interrupted ones resume, so the same command finishes a sweep.
    hydra/launcher=joblib hydra.launcher.n_jobs=2     two cells at a time on this machine
    hydra/launcher=slurm hydra.launcher.partition=P   one SLURM job per unfinished cell
  A locked, refused or failing cell does not stop the others: the sweep names it at its end and
  exits 1. Progress at any time: python -m erci.sweep.progress <results_dir>

  == Read more (docs/ in the source tree) ==
  docs/design.md    the config groups and the modules they configure
  docs/causal.md    the causal module; "Readings": the switches behind erci_text and perci_text
  docs/runs.md      where runs go, resume, overwrite, locks, sweeps and their failures
  docs/cluster.md   sweeps on SLURM;  docs/protocol.md: the profiles and the paper's protocol
  Hydra's own flags (--cfg, --info, --multirun, --config-dir): erci-train --hydra-help
