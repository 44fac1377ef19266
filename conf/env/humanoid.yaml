# gymnasium MuJoCo Humanoid-v5: 17-D actions in [-0.4, 0.4] (rescaled to [-1, 1]);
# random episodes end after about 20 steps (the torso falls).
name: humanoid
id: Humanoid-v5
family: gym
learning_starts: 1000
