# @package _global_
# `make demo`: one small ERCI run that a 2-core machine trains in a few minutes, with real
# causal refreshes. Sized for Pendulum-v1 (env=pendulum, 200-step episodes): 60 episodes
# (12,000 steps, the first 1,000 random, where TD3 learns to swing up); a temporary buffer of
# 3,000 transitions, so each of the 4 refreshes holds 15 episodes, above causal.min_episodes
# (10; with fewer every refresh falls back and nothing is reweighted).
profile:
  name: demo
  episodes: 60
  seeds: [0]
  checkpoint_every: 10
env:
  learning_starts: 1000
buffer:
  temp_capacity: 3000
