# highway-env highway-v0, continuous actions (throttle, steering). Reward: highway-env's
# normalised speed reward minus collision, the paper's Eq. 7. 40 steps (40 s at 1 Hz).
# The quick profile switches to highway-fast-v0 (about 10x faster to simulate, 30 steps).
name: highway
id: highway-v0
fast_id: highway-fast-v0
family: highway
learning_starts: 200
highway_config:
  action:
    type: ContinuousAction
    longitudinal: true
    lateral: true
