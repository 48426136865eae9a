# fab4d calibration run: written by `fab calibrate plan`, grown by `record` and `measure`.
# angles: angle_rad (radians) or angle_deg (degrees); lengths in mm; + = valley seen from the front
schema_version: 1
kind: fab4d-calibration-run
run_id: example-2
created: '2026-12-14T04:17:07Z'
operator: null
film: null
resin: null
h_mm: 0.3
d_mm: 0.3
exposure_s: null
oven_temp_c: null
oven_time_s: null
marker:
  dictionary: DICT_4X4_50
  side_mm: 20.0
notes: 'synthetic example (angles drawn from the paper law plus noise); its coupon
  bundle is not shipped: re-create it with fab calibrate plan'
coupon:
  bundle: example-run2.coupon
  panel_mm: 31.0
  spacing_mm: 6.0
  seed: 1
  marker_sheets:
  - example-run2.coupon/markers.png
  - example-run2.coupon/markers.svg
  - example-run2.coupon/markers-p2.png
  - example-run2.coupon/markers-p2.svg
hinges:
- id: 0
  width_mm: 0.5
  direction: valley
  markers:
  - 0
  - 1
  replicate: 0
  slot: 1
- id: 1
  width_mm: 0.5
  direction: mountain
  markers:
  - 2
  - 3
  replicate: 0
  slot: 21
- id: 2
  width_mm: 1.0
  direction: valley
  markers:
  - 4
  - 5
  replicate: 0
  slot: 7
- id: 3
  width_mm: 1.0
  direction: mountain
  markers:
  - 6
  - 7
  replicate: 0
  slot: 17
- id: 4
  width_mm: 1.5
  direction: valley
  markers:
  - 8
  - 9
  replicate: 0
  slot: 16
- id: 5
  width_mm: 1.5
  direction: mountain
  markers:
  - 10
  - 11
  replicate: 0
  slot: 23
- id: 6
  width_mm: 2.0
  direction: valley
  markers:
  - 12
  - 13
  replicate: 0
  slot: 22
- id: 7
  width_mm: 2.0
  direction: mountain
  markers:
  - 14
  - 15
  replicate: 0
  slot: 15
- id: 8
  width_mm: 2.5
  direction: valley
  markers:
  - 16
  - 17
  replicate: 0
  slot: 20
- id: 9
  width_mm: 2.5
  direction: mountain
  markers:
  - 18
  - 19
  replicate: 0
  slot: 11
- id: 10
  width_mm: 3.0
  direction: valley
  markers:
  - 20
  - 21
  replicate: 0
  slot: 2
- id: 11
  width_mm: 3.0
  direction: mountain
  markers:
  - 22
  - 23
  replicate: 0
  slot: 12
- id: 12
  width_mm: 0.5
  direction: valley
  markers:
  - 24
  - 25
  replicate: 1
  slot: 10
- id: 13
  width_mm: 0.5
  direction: mountain
  markers:
  - 26
  - 27
  replicate: 1
  slot: 3
- id: 14
  width_mm: 1.0
  direction: valley
  markers:
  - 28
  - 29
  replicate: 1
  slot: 4
- id: 15
  width_mm: 1.0
  direction: mountain
  markers:
  - 30
  - 31
  replicate: 1
  slot: 5
- id: 16
  width_mm: 1.5
  direction: valley
  markers:
  - 32
  - 33
  replicate: 1
  slot: 8
- id: 17
  width_mm: 1.5
  direction: mountain
  markers:
  - 34
  - 35
  replicate: 1
  slot: 0
- id: 18
  width_mm: 2.0
  direction: valley
  markers:
  - 36
  - 37
  replicate: 1
  slot: 9
- id: 19
  width_mm: 2.0
  direction: mountain
  markers:
  - 38
  - 39
  replicate: 1
  slot: 14
- id: 20
  width_mm: 2.5
  direction: valley
  markers:
  - 40
  - 41
  replicate: 1
  slot: 18
- id: 21
  width_mm: 2.5
  direction: mountain
  markers:
  - 42
  - 43
  replicate: 1
  slot: 13
- id: 22
  width_mm: 3.0
  direction: valley
  markers:
  - 44
  - 45
  replicate: 1
  slot: 6
- id: 23
  width_mm: 3.0
  direction: mountain
  markers:
  - 46
  - 47
  replicate: 1
  slot: 19
records:
- hinge: 0
  angle_rad: 0.6422465307206983
  source: synthetic
  time: '2026-12-14T00:00:00Z'
  note: synthetic example, not a measurement
- hinge: 1
  angle_rad: -0.6335094934062219
  source: synthetic
  time: '2026-12-14T00:00:00Z'
  note: synthetic example, not a measurement
- hinge: 2
  angle_rad: 0.8026521826159336
  source: synthetic
  time: '2026-12-14T00:00:00Z'
  note: synthetic example, not a measurement
- hinge: 3
  angle_rad: -0.8035992885755148
  source: synthetic
  time: '2026-12-14T00:00:00Z'
  note: synthetic example, not a measurement
- hinge: 4
  angle_rad: 1.0598446264323662
  source: synthetic
  time: '2026-12-14T00:00:00Z'
  note: synthetic example, not a measurement
- hinge: 5
  angle_rad: -0.9264283797781107
  source: synthetic
  time: '2026-12-14T00:00:00Z'
  note: synthetic example, not a measurement
- hinge: 6
  angle_rad: 1.0875539203660531
  source: synthetic
  time: '2026-12-14T00:00:00Z'
  note: synthetic example, not a measurement
- hinge: 7
  angle_rad: -1.0717658465285644
  source: synthetic
  time: '2026-12-14T00:00:00Z'
  note: synthetic example, not a measurement
- hinge: 8
  angle_rad: 1.3132941607532465
  source: synthetic
  time: '2026-12-14T00:00:00Z'
  note: synthetic example, not a measurement
- hinge: 9
  angle_rad: -1.340154404623125
  source: synthetic
  time: '2026-12-14T00:00:00Z'
  note: synthetic example, not a measurement
- hinge: 10
  angle_rad: 1.4417419453434221
  source: synthetic
  time: '2026-12-14T00:00:00Z'
  note: synthetic example, not a measurement
- hinge: 11
  angle_rad: -1.4037177300096293
  source: synthetic
  time: '2026-12-14T00:00:00Z'
  note: synthetic example, not a measurement
- hinge: 12
  angle_rad: 0.5712051514371792
  source: synthetic
  time: '2026-12-14T00:00:00Z'
  note: synthetic example, not a measurement
- hinge: 13
  angle_rad: -0.6484398456529619
  source: synthetic
  time: '2026-12-14T00:00:00Z'
  note: synthetic example, not a measurement
- hinge: 14
  angle_rad: 0.819958251007864
  source: synthetic
  time: '2026-12-14T00:00:00Z'
  note: synthetic example, not a measurement
- hinge: 15
  angle_rad: -0.8094810445923779
  source: synthetic
  time: '2026-12-14T00:00:00Z'
  note: synthetic example, not a measurement
- hinge: 16
  angle_rad: 0.9128622134859712
  source: synthetic
  time: '2026-12-14T00:00:00Z'
  note: synthetic example, not a measurement
- hinge: 17
  angle_rad: -0.959864158724387
  source: synthetic
  time: '2026-12-14T00:00:00Z'
  note: synthetic example, not a measurement
- hinge: 18
  angle_rad: 1.1204845416207303
  source: synthetic
  time: '2026-12-14T00:00:00Z'
  note: synthetic example, not a measurement
- hinge: 19
  angle_rad: -1.1258253950896142
  source: synthetic
  time: '2026-12-14T00:00:00Z'
  note: synthetic example, not a measurement
- hinge: 20
  angle_rad: 1.3266694577232983
  source: synthetic
  time: '2026-12-14T00:00:00Z'
  note: synthetic example, not a measurement
- hinge: 21
  angle_rad: -1.292748989164584
  source: synthetic
  time: '2026-12-14T00:00:00Z'
  note: synthetic example, not a measurement
- hinge: 22
  angle_rad: 1.4832560513106376
  source: synthetic
  time: '2026-12-14T00:00:00Z'
  note: synthetic example, not a measurement
- hinge: 23
  angle_rad: -1.451246652078531
  source: synthetic
  time: '2026-12-14T00:00:00Z'
  note: synthetic example, not a measurement
