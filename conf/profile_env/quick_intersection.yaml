# @package _global_
# quick x intersection: 200 episodes of <= 13 steps (crashes end most of them within ~4
# steps early on); learning starts after 100 steps; refresh every 200 transitions.
profile:
  episodes: 200
env:
  learning_starts: 100
buffer:
  temp_capacity: 200
