# @package _global_
# quick x racetrack: 60 episodes capped at 100 steps (the full task allows 1500, which
# alone would take longer than the whole quick grid; random steering leaves the track
# within ~11 steps); learning starts after 150 steps; refresh every 400 transitions.
profile:
  episodes: 60
env:
  max_episode_steps: 100
  learning_starts: 150
buffer:
  temp_capacity: 400
