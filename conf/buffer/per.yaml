# Proportional PER (Schaul et al. 2016): P(i) ~ (|delta_i| + eps)^alpha, new transitions
# at the max priority, IS weights (N P(i))^-beta / max over the batch, beta annealed
# linearly from beta_start to beta_end over the run's episodes.
name: per
capacity: 1000000
alpha: 0.6
beta_start: 0.4
beta_end: 1.0
priority_eps: 1.0e-6
