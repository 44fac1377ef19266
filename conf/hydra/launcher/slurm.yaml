# SLURM through submitit: python -m erci.train -m +experiment=table1 profile=paper \
#     seed=0,1,2,3,4 hydra/launcher=slurm hydra.launcher.partition=cpu
# One CPU job per cell. SLURM sends SIGUSR1 three minutes before the time limit; the run
# then checkpoints at the end of its episode and exits, and resubmitting the same command
# resumes every unfinished cell (finished ones are skipped).
defaults:
  - submitit_slurm

partition: null
timeout_min: 720
cpus_per_task: 2
mem_gb: 8
nodes: 1
tasks_per_node: 1
array_parallelism: 64
additional_parameters:
  signal: USR1@180
