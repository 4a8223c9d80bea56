# Entering a 100 km/h section at 126 km/h with a slower car ahead: the planner starts above the
# limit (Apollo relaxes the speed bound to max(limit, v0)), slows to the limit and overtakes.
name: above the limit
road: {lanes: 2, lane_width: 3.75, length: 2500.0}
speed_limit_kmh: 100.0
duration: 30.0
ego: {lane: 0, s: 0.0, speed_kmh: 126.0, cruise_kmh: 100.0}
traffic:
  - {name: V1, lane: 0, s: 120.0, speed_kmh: 70.0}
