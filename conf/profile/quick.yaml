# @package _global_
# Reduced scale for a 2-core laptop (the whole Table 1 grid in about an hour): fewer
# episodes, 2 seeds, highway-fast-v0 instead of highway-v0, and temporary buffers small
# enough that the causal module runs several times per run. Per-environment budgets live
# in profile_env/quick_<env>.yaml (episodes, racetrack's episode cap, temp_capacity).
profile:
  name: quick
  episodes: 100
  seeds: [0, 1]
  checkpoint_every: 10
env:
  fast: true
buffer:
  temp_capacity: 2000
