# @package _global_
# Reduced scale for a 2-core laptop: fewer episodes (per environment, below), 2 seeds,
# highway-fast-v0 instead of highway-v0, a temporary buffer small enough that the causal
# module runs several times per run.
profile:
  name: quick
  episodes: 100
  seeds: [0, 1]
  checkpoint_every: 10
  env_episodes:
    highway: 60
    intersection: 150
    racetrack: 60
    reacher: 200
    humanoid: 200
env:
  fast: true
buffer:
  temp_capacity: 2000
