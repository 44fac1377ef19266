# @package _global_
# The paper's protocol: the first 1000 training episodes, 5 seeds, highway-v0. The
# temporary buffer is sized so the causal module runs several times per run.
profile:
  name: paper
  episodes: 1000
  seeds: [0, 1, 2, 3, 4]
  checkpoint_every: 25
env:
  fast: false
buffer:
  temp_capacity: 10000
