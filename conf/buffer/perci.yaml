# PERCI (paper RQ3): TD priorities and causal weights in two arrays of equal size, each
# normalised; p_i = (1 - mu) * p_td_i + mu * w_i, w = softmax(z / temperature) as for
# ERCI; IS weights from p_i.
name: perci
capacity: 1000000
alpha: 0.6
beta_start: 0.4
beta_end: 1.0
priority_eps: 1.0e-6
eta: 0.5
temperature: 1.0
temp_capacity: 100000
signed_strength: false
strength_scale: outcome_sd   # z = tau / sd(return) per refresh, as for ERCI
strengths: causal
