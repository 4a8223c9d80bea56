# An example scenario file, in the layout of the shipped ones (lcpersona/data/scenarios/; every
# field and its unit: lcpersona/sim/scenario.py): three lanes at 120 km/h, a truck at 80 km/h
# ahead in the ego's lane and a faster car coming up in the middle lane, so the ego waits for it to
# pass, overtakes the truck and returns right.
name: example, overtake a truck on three lanes
road:
  lanes: 3
  lane_width: 3.5      # [m]
  length: 3000.0       # [m]
speed_limit_kmh: 120.0
duration: 40.0         # [s]
ego:
  lane: 0
  s: 0.0               # [m] rear axle
  speed_kmh: 110.0
  cruise_kmh: 110.0
traffic:
  - {name: T, lane: 0, s: 60.0, speed_kmh: 80.0}     # the truck, 60 m ahead
  - {name: P, lane: 1, s: -40.0, speed_kmh: 125.0}   # the faster car, 40 m behind in the middle lane
