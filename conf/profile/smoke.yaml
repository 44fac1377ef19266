# @package _global_
# Seconds per run: for tests. Tiny budgets, learning from the first steps. Profiles set
# values of other groups (buffer.temp_capacity, env.learning_starts, env.fast) as
# defaults; command-line overrides still win.
profile:
  name: smoke
  episodes: 2
  seeds: [0]
  checkpoint_every: 1
env:
  fast: true
  learning_starts: 32
buffer:
  temp_capacity: 64
