# @package _global_
# paper x intersection: episodes are <= 13 steps, so 1000 episodes are ~10,000 steps:
# a 2,000-transition temporary buffer keeps the causal module running several times.
buffer:
  temp_capacity: 2000
