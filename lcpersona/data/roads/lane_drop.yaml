# A 7.4 km motorway at 130 km/h whose right lane of three ends after 1.6 km (a lane drop: its
# traffic merges left), then two lanes with an on-ramp and an off-ramp, the third shipped network
# (lcpersona.sim.sumo_net.build_network builds `lane_drop.net.xml`). The ego drives the two lanes
# that run through; the dropped lane is an extra lane on its right, like an acceleration lane.
name: lane-drop motorway
lanes: 2
lane_width: 3.75        # [m]
speed_kmh: 130.0
alignment:
  - {straight: 1200.0}
  - {arc: {radius: 1500.0, angle: 18.0}}
  - {straight: 1000.0}
  - {arc: {radius: 1100.0, angle: -15.0}}
  - {straight: 2000.0}
  - {arc: {radius: 2500.0, angle: 8.0}}
  - {straight: 2100.0}
ramps:
  - {kind: lane, at: 0.0, lane_length: 1600.0}
  - {kind: entry, at: 3000.0, lane_length: 250.0, length: 400.0, speed_kmh: 80.0}
  - {kind: exit, at: 5600.0, lane_length: 200.0, length: 350.0, speed_kmh: 80.0}
