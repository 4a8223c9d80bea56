# A broken-down car in the right lane while a platoon at 55 km/h fills the left lane: no gap, so the
# car brakes and stops behind it (STOP_GAP), waits for the platoon to pass, then pulls out around it.
name: stopped car, left lane occupied
road: {lanes: 2, lane_width: 3.75, length: 2500.0}
speed_limit_kmh: 130.0
duration: 40.0
ego: {lane: 0, s: 0.0, speed_kmh: 60.0, cruise_kmh: 60.0}
traffic:
  - {name: stopped, lane: 0, s: 90.0, speed_kmh: 0.0}
  - {name: P1, lane: 1, s: 30.0, speed_kmh: 55.0}
  - {name: P2, lane: 1, s: 12.0, speed_kmh: 55.0}
  - {name: P3, lane: 1, s: -6.0, speed_kmh: 55.0}
  - {name: P4, lane: 1, s: -24.0, speed_kmh: 55.0}
  - {name: P5, lane: 1, s: -42.0, speed_kmh: 55.0}
  - {name: P6, lane: 1, s: -60.0, speed_kmh: 55.0}
  - {name: P7, lane: 1, s: -78.0, speed_kmh: 55.0}
  - {name: P8, lane: 1, s: -96.0, speed_kmh: 55.0}
