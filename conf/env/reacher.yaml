# gymnasium MuJoCo Reacher-v5: 50 steps per episode, random policy about -43.
name: reacher
id: Reacher-v5
family: gym
learning_starts: 1000
