# @package _global_
# quick x reacher: 100 episodes of 50 steps (5,000 steps); 5 causal refreshes.
profile:
  episodes: 100
buffer:
  temp_capacity: 1000
