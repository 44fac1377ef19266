# @package _global_
# quick x intersection: 120 episodes of <= 13 steps (crashes end most of them within ~4
# steps early on; the environment simulates at only ~6-9 steps/s, which makes it the
# slowest cell per step); learning starts after 100 steps; refresh every 200 transitions.
profile:
  episodes: 120
env:
  learning_starts: 100
buffer:
  temp_capacity: 200
