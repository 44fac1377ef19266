# @package _global_
# quick x intersection: 120 episodes of <= 13 steps (random actions: 31 of 40 episodes run
# the full 13 steps, 7 crash, 2 arrive at the destination; docs/protocol.md); the
# environment simulates at only ~6-9 steps/s, which makes it the slowest cell per step;
# learning starts after 100 steps; refresh every 200 transitions.
profile:
  episodes: 120
env:
  learning_starts: 100
buffer:
  temp_capacity: 200
