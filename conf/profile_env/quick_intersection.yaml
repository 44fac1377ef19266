# @package _global_
# quick x intersection: 100 episodes of <= 13 steps; refresh every 200 transitions.
profile:
  episodes: 100
buffer:
  temp_capacity: 200
