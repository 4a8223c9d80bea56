# The paper's lane-change scenario in lcpersona's layout: ego at 126 km/h, three vehicles at
# 80 km/h, spacing d = v_rel * TTC with TTC = 5.5 s (d = 70.4 m). V1 ahead in the ego's lane at d,
# V2 in the adjacent (left) lane at 2d, V3 back in the ego's lane at 3d. The ego keeps right when
# it can, so it weaves past all three: left, right, left, right.
name: three-vehicle weave
road:
  lanes: 2
  lane_width: 3.75     # [m]
  length: 2500.0       # [m]
speed_limit_kmh: 130.0
duration: 40.0         # [s]
ttc: 5.5               # [s], spacing d = (v_ego - v_vehicle) * ttc
ego:
  lane: 0
  s: 0.0               # [m] rear axle
  speed_kmh: 126.0
  cruise_kmh: 126.0
traffic:
  - {name: V1, lane: 0, spacing: 1, speed_kmh: 80.0}
  - {name: V2, lane: 1, spacing: 2, speed_kmh: 80.0}
  - {name: V3, lane: 0, spacing: 3, speed_kmh: 80.0}
