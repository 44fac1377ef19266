# @package _global_
# quick x reacher: 150 episodes of 50 steps (7,500 steps); 5 causal refreshes of 30 episodes.
profile:
  episodes: 150
buffer:
  temp_capacity: 1500
