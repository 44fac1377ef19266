# highway-env intersection-v2 (v0/v1 are marked out of date by highway-env 1.12).
# v2 defaults to discrete meta-actions: the full continuous action dict is given here
# (highway-env replaces a top-level key whole). At most 13 steps; collision -5.
name: intersection
id: intersection-v2
family: highway
learning_starts: 200
highway_config:
  action:
    type: ContinuousAction
    steering_range: [-1.0471975511965976, 1.0471975511965976]
    longitudinal: true
    lateral: true
    dynamical: true
    target_speeds: [0, 4.5, 9]
