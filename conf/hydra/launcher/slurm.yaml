# SLURM through submitit: python -m erci.train -m +experiment=table1 profile=paper \
#     seed=0,1,2,3,4 hydra/launcher=slurm hydra.launcher.partition=cpu
# One CPU job per unfinished cell (finished cells are not submitted). SLURM sends SIGUSR1
# signal_delay_s before the time limit (or on `scancel --signal=USR1`); the run checkpoints
# at the end of its episode and submitit requeues the job, which resumes it. Up to
# max_num_timeout requeues after time-outs per cell; pre-emptions are requeued without a
# bound (submitit's rule). The launcher polls sacct: the cluster needs job accounting
# (slurmdbd). docs/cluster.md says what was tested and how.
defaults:
  - submitit_slurm

_target_: hydra_plugins.erci_launcher.slurm_launcher.ErciSlurmLauncher
partition: null
timeout_min: 720
cpus_per_task: 2
mem_gb: 8
nodes: 1
tasks_per_node: 1
array_parallelism: 64
# The warning must leave time to finish the episode under way and write the checkpoint.
# Longest episode in the committed quick runs: 3.2 s; a paper-profile Racetrack episode
# (1500 steps at the ~29 ms/step of the quick runs' 100-step episodes) ~45 s. 180 s is 4x
# that; SLURM may send the signal up to 60 s earlier, never later.
signal_delay_s: 180
max_num_timeout: 3
