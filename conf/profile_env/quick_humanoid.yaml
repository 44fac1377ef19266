# @package _global_
# quick x humanoid: 150 episodes (early episodes end after ~20 steps when the torso falls,
# so ~3,000 steps); learning starts after 500 steps; refresh every 600 transitions.
profile:
  episodes: 150
env:
  learning_starts: 500
buffer:
  temp_capacity: 600
