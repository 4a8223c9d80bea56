# A slower car cuts in 40 m ahead while two faster cars pass on the left: the ego must brake before a
# gap opens, then overtakes the cut-in car and returns right.
name: cut-in, brake before the gap opens
road: {lanes: 2, lane_width: 3.75, length: 3000.0}
speed_limit_kmh: 130.0
duration: 40.0
ego: {lane: 0, s: 0.0, speed_kmh: 100.0, cruise_kmh: 100.0}
traffic:
  - {name: C, lane: 1, s: 40.0, speed_kmh: 70.0, change_lane: 0, change_at: 1.0, change_duration: 3.0}
  - {name: F1, lane: 1, s: -10.0, speed_kmh: 115.0}
  - {name: F2, lane: 1, s: -35.0, speed_kmh: 115.0}
