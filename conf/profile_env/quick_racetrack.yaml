# @package _global_
# quick x racetrack: 30 episodes capped at 150 steps (the full task allows 1500, which
# alone would take longer than the whole quick grid); refresh every 600 transitions.
profile:
  episodes: 30
env:
  max_episode_steps: 150
buffer:
  temp_capacity: 600
