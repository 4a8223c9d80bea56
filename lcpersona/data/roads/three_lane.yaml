# A 7.6 km three-lane motorway at 120 km/h (3.5 m lanes) with two on-ramps and an off-ramp on
# curves, the second shipped network (lcpersona.sim.sumo_net.build_network builds
# `three_lane.net.xml`).
name: three-lane motorway
lanes: 3
lane_width: 3.5         # [m]
speed_kmh: 120.0
alignment:
  - {straight: 900.0}
  - {arc: {radius: 1200.0, angle: -20.0}}
  - {straight: 1100.0}
  - {arc: {radius: 900.0, angle: 25.0}}
  - {straight: 1300.0}
  - {arc: {radius: 2000.0, angle: -10.0}}
  - {straight: 1400.0}
  - {arc: {radius: 1500.0, angle: 12.0}}
  - {straight: 1100.0}
ramps:
  - {kind: entry, at: 1200.0, lane_length: 250.0, length: 400.0, speed_kmh: 80.0}
  - {kind: exit, at: 4300.0, lane_length: 200.0, length: 350.0, speed_kmh: 70.0}
  - {kind: entry, at: 5600.0, lane_length: 250.0, length: 400.0, speed_kmh: 80.0}
