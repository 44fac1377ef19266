# highway-env racetrack-v1 (racetrack-v0 warns in favour of v1): continuous lateral
# control (steering only, as highway-env's default), 5 Hz for 300 s, i.e. up to 1500
# steps. Random actions leave the track within 9 steps (median; mean 11, max 37 of 200
# episodes); a hand-written lane keeper collides with the other car after 40-112 steps.
# No cap outside the quick profile: the task stays the one highway-env defines, and the
# episodes measured are far from 1500 steps (docs/protocol.md).
name: racetrack
id: racetrack-v1
family: highway
learning_starts: 500
highway_config:
  action:
    type: ContinuousAction
    longitudinal: false
    lateral: true
    target_speeds: [0, 5, 10]
