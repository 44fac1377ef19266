# DDPG (Lillicrap et al. 2015) = TD3 with one critic, no target smoothing, policy delay 1.
# erci/agents/td3.py enforces these three flags for name=ddpg.
name: ddpg
hidden_sizes: [256, 256]
actor_lr: 3.0e-4
critic_lr: 3.0e-4
gamma: 0.99
tau: 0.005
batch_size: 256
exploration_noise: 0.1
n_critics: 1
policy_delay: 1
target_noise: 0.0
target_noise_clip: 0.5
gradient_steps: 1
td_priority: max
batched_critics: true  # the critics as one stacked network (same function, fewer kernels)
manual_backward: true  # the stacked critics' and actor's hand-derived backward (autograd's bits, no graph)
fused_adam: true       # torch's fused Adam kernel (same update, ~3x faster step on CPU)
