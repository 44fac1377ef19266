# Pendulum-v1: no extra dependency; the environment of the fast learning tests.
name: pendulum
id: Pendulum-v1
family: gym
learning_starts: 1000
