# TD3 (Fujimoto et al. 2018): twin critics, target policy smoothing, delayed actor.
name: td3
hidden_sizes: [256, 256]
actor_lr: 3.0e-4
critic_lr: 3.0e-4
gamma: 0.99
tau: 0.005
batch_size: 256
exploration_noise: 0.1
n_critics: 2
policy_delay: 2
target_noise: 0.2
target_noise_clip: 0.5
gradient_steps: 1
td_priority: max      # PER priority from the twin critics: max or mean of |TD error|
batched_critics: true  # the critics as one stacked network (same function, fewer kernels)
manual_backward: true  # the stacked critics' and actor's hand-derived backward (autograd's bits, no graph)
fused_adam: true       # torch's fused Adam kernel (same update, ~3x faster step on CPU)
