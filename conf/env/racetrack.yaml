# highway-env racetrack-v1 (racetrack-v0 warns in favour of v1): continuous lateral
# control (steering only, as highway-env's default), 5 Hz for 300 s, i.e. up to 1500
# steps; random actions leave the track within about 10 steps.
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
