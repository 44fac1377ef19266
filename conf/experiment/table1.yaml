# @package _global_
# The paper's Table 1 grid: 5 environments x 2 algorithms x 4 replay variants x seeds.
#   python -m erci.train -m +experiment=table1 profile=quick          (seeds 0,1)
#   python -m erci.train -m +experiment=table1 profile=paper seed=0,1,2,3,4
# A seed list on the command line replaces the one below. Finished cells are skipped,
# interrupted ones resume from their checkpoint.
hydra:
  sweeper:
    params:
      env: highway,intersection,racetrack,reacher,humanoid
      algo: ddpg,td3
      buffer: uniform,erci,per,perci
      seed: 0,1
logging:
  progress_bar: false
# one torch thread per cell: the joblib/SLURM workers run cells side by side
torch_threads: 1
