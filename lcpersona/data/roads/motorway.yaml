# lcpersona's default motorway: 8.4 km, two through lanes at 130 km/h, four curves (R 800-3000 m),
# two on-ramps (each with an acceleration lane, the third lane of the junction) and two off-ramps
# (each with a deceleration lane). `netconvert` builds `motorway.net.xml` from it
# (lcpersona.sim.sumo_net.build_network); the route is the main carriageway, start to end.
name: lcpersona motorway
lanes: 2
lane_width: 3.75        # [m]
speed_kmh: 130.0
# The carriageway's left edge in driving order: straight pieces [m] and arcs
# (radius [m], angle [deg]; a positive angle turns left).
alignment:
  - {straight: 1500.0}
  - {arc: {radius: 1500.0, angle: 15.0}}
  - {straight: 1200.0}
  - {arc: {radius: 1000.0, angle: -18.0}}
  - {straight: 800.0}
  - {arc: {radius: 3000.0, angle: 8.0}}
  - {straight: 1000.0}
  - {arc: {radius: 800.0, angle: -12.0}}
  - {straight: 2600.0}
# Ramps on the right (kind: entry = on-ramp, exit = off-ramp). `at` is where the extra lane starts
# [m along the left edge]; it is `lane_length` long; the ramp road itself is `length` long and joins
# the extra lane at its upstream end (entry) or leaves it at its downstream end (exit).
ramps:
  - {kind: entry, at: 1000.0, lane_length: 300.0, length: 400.0, speed_kmh: 80.0}
  - {kind: exit, at: 3300.0, lane_length: 250.0, length: 400.0, speed_kmh: 80.0}
  - {kind: entry, at: 4600.0, lane_length: 250.0, length: 400.0, speed_kmh: 80.0}
  - {kind: exit, at: 7200.0, lane_length: 250.0, length: 400.0, speed_kmh: 80.0}
