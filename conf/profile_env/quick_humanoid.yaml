# @package _global_
# quick x humanoid: 100 episodes (early episodes end after ~20 steps when the torso
# falls); a 500-transition temporary buffer gives several refreshes.
profile:
  episodes: 100
buffer:
  temp_capacity: 500
