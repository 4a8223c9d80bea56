# Congestion at 50 km/h: a truck at 30 km/h ahead, the left lane moving at 45 km/h in a queue with
# one gap beside the ego. The lane change is slow and at low speed, into a tight gap.
name: congested lane change into a gap
road: {lanes: 2, lane_width: 3.75, length: 2500.0}
speed_limit_kmh: 80.0
duration: 40.0
ego: {lane: 0, s: 0.0, speed_kmh: 50.0, cruise_kmh: 60.0}
traffic:
  - {name: truck, lane: 0, s: 45.0, speed_kmh: 30.0, length: 12.0, width: 2.5}
  - {name: Q1, lane: 1, s: 70.0, speed_kmh: 45.0}
  - {name: Q2, lane: 1, s: 48.0, speed_kmh: 45.0}
  - {name: Q3, lane: 1, s: 26.0, speed_kmh: 45.0}
  - {name: Q4, lane: 1, s: -20.0, speed_kmh: 45.0}
  - {name: Q5, lane: 1, s: -42.0, speed_kmh: 45.0}
