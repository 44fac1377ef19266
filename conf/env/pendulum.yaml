# Pendulum-v1: no extra dependency; the environment of the fast learning tests.
defaults:
  - base_env
  - _self_

name: pendulum
id: Pendulum-v1
family: gym
learning_starts: 1000
