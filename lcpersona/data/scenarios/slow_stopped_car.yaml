# Creeping at 10 km/h in a jam with a stopped car 20 m ahead and a free left lane: the car must not
# touch it while it pulls out (footprint checks along the whole path and speed profile).
name: slow, stopped car ahead
road: {lanes: 2, lane_width: 3.75, length: 2500.0}
speed_limit_kmh: 130.0
duration: 20.0
ego: {lane: 0, s: 0.0, speed_kmh: 10.0, cruise_kmh: 10.0}
traffic:
  - {name: stopped, lane: 0, s: 20.0, speed_kmh: 0.0}
