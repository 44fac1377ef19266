# @package _global_
# quick x highway: highway-fast-v0 (profile quick sets env.fast), 60 episodes of <= 30
# steps; refresh every 300 transitions (>= 10 episodes).
profile:
  episodes: 60
buffer:
  temp_capacity: 300
