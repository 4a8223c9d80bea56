# Following a car at 80 km/h with a free left lane: the ego changes lanes and recovers its
# 126 km/h cruise speed (the acceleration and speed-tracking weights act), then returns right.
name: overtake and recover cruise speed
road: {lanes: 2, lane_width: 3.75, length: 3000.0}
speed_limit_kmh: 130.0
duration: 40.0
ego: {lane: 0, s: 0.0, speed_kmh: 80.0, cruise_kmh: 126.0}
traffic:
  - {name: V1, lane: 0, s: 40.0, speed_kmh: 80.0}
