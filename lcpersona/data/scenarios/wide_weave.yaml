# The paper's weave with room for slow lane changes: the same layout as three_vehicle, spacing from
# TTC 9 s instead of 5.5 s (d = 115 m). At the paper's spacing a lane change that lasts more than
# about 7 s no longer fits between the cars: traffic forces the 2nd and 3rd change, so the
# strongest conservative behaviours cannot show there (docs/intensity.md).
name: wide weave
road:
  lanes: 2
  lane_width: 3.75     # [m]
  length: 3000.0       # [m]
speed_limit_kmh: 130.0
duration: 45.0         # [s]
ttc: 9.0               # [s], spacing d = (v_ego - v_vehicle) * ttc
ego:
  lane: 0
  s: 0.0               # [m] rear axle
  speed_kmh: 126.0
  cruise_kmh: 126.0
traffic:
  - {name: V1, lane: 0, spacing: 1, speed_kmh: 80.0}
  - {name: V2, lane: 1, spacing: 2, speed_kmh: 80.0}
  - {name: V3, lane: 0, spacing: 3, speed_kmh: 80.0}
