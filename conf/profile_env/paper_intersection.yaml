# @package _global_
# paper x intersection: episodes are <= 13 steps (random actions: 12 on average), so 1000
# episodes are ~12,000 steps: a 2,000-transition temporary buffer keeps the causal module
# running about six times.
buffer:
  temp_capacity: 2000
