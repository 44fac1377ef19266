# ERCI (paper Eq. 6): p_i = (1 - mu)/N + mu * w_i, w = softmax(z / temperature) over the
# stored transitions, z the causal strength made scale-free (strength_scale: tau divided by
# the refresh's standard deviation of the return), mu = eta * sqrt(E_max^2 - E_cur^2) / E_max.
# The causal module runs whenever temp_capacity new transitions have arrived (paper:
# 100,000; profiles shrink it).
name: erci
capacity: 1000000
eta: 0.5
temperature: 1.0
temp_capacity: 100000
importance_sampling: false   # the paper uses none; true applies (N P(i))^-beta / max
beta_start: 0.4
beta_end: 1.0
signed_strength: false       # false: priority from |z| (factors behind drops count too)
strength_scale: outcome_sd   # outcome_sd: z = tau / sd(return) per refresh; none: raw tau (collapses)
strengths: causal            # causal | shuffled (the placebo, buffer=erci_placebo) | zero (the flat control, buffer=erci_flat)
