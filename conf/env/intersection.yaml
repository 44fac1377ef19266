# highway-env intersection-v2 (v0/v1 are marked out of date by highway-env 1.12) as
# erci/intersection-v2: the same environment whose arrival means the exit lane of the
# destination (highway-env counts any exit lane, and continuous steering reaches the
# starting road's own exit lane within 1-3 steps; see erci/envs/intersection.py and
# docs/protocol.md). v2 defaults to discrete meta-actions and the discrete observation:
# the observation and action below are those of highway-env's continuous variant
# (ContinuousIntersectionEnv, intersection-v1), which observes the lane offsets
# (long_off, lat_off, ang_off) steering needs. highway-env replaces a top-level key
# whole, so both dicts are given in full. Destination o1 (left turn) is highway-env's
# default. At most 13 steps; collision -5, arrival 1.
name: intersection
id: erci/intersection-v2
family: highway
learning_starts: 200
highway_config:
  destination: o1
  observation:
    type: Kinematics
    vehicles_count: 5
    features: [presence, x, y, vx, vy, long_off, lat_off, ang_off]
    features_range:
      x: [-100, 100]
      y: [-100, 100]
      vx: [-20, 20]
      vy: [-20, 20]
    absolute: true
    flatten: false
    observe_intentions: false
  action:
    type: ContinuousAction
    steering_range: [-1.0471975511965976, 1.0471975511965976]
    longitudinal: true
    lateral: true
    dynamical: true
    target_speeds: [0, 4.5, 9]
