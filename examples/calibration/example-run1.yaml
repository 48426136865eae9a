# fab4d calibration run: written by `fab calibrate plan`, grown by `record` and `measure`.
# angles: angle_rad (radians) or angle_deg (degrees); lengths in mm; + = valley seen from the front
schema_version: 1
kind: fab4d-calibration-run
run_id: example-1
created: '2026-12-14T04:17:06Z'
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
  bundle: example-run1.coupon
  panel_mm: 31.0
  spacing_mm: 6.0
  seed: 0
  marker_sheets:
  - example-run1.coupon/markers.png
  - example-run1.coupon/markers.svg
  - example-run1.coupon/markers-p2.png
  - example-run1.coupon/markers-p2.svg
hinges:
- id: 0
  width_mm: 0.5
  direction: valley
  markers:
  - 0
  - 1
  replicate: 0
  slot: 18
- id: 1
  width_mm: 0.5
  direction: mountain
  markers:
  - 2
  - 3
  replicate: 0
  slot: 4
- id: 2
  width_mm: 1.0
  direction: valley
  markers:
  - 4
  - 5
  replicate: 0
  slot: 21
- id: 3
  width_mm: 1.0
  direction: mountain
  markers:
  - 6
  - 7
  replicate: 0
  slot: 10
- id: 4
  width_mm: 1.5
  direction: valley
  markers:
  - 8
  - 9
  replicate: 0
  slot: 11
- id: 5
  width_mm: 1.5
  direction: mountain
  markers:
  - 10
  - 11
  replicate: 0
  slot: 2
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
  slot: 6
- id: 8
  width_mm: 2.5
  direction: valley
  markers:
  - 16
  - 17
  replicate: 0
  slot: 23
- id: 9
  width_mm: 2.5
  direction: mountain
  markers:
  - 18
  - 19
  replicate: 0
  slot: 3
- id: 10
  width_mm: 3.0
  direction: valley
  markers:
  - 20
  - 21
  replicate: 0
  slot: 20
- id: 11
  width_mm: 3.0
  direction: mountain
  markers:
  - 22
  - 23
  replicate: 0
  slot: 8
- id: 12
  width_mm: 0.5
  direction: valley
  markers:
  - 24
  - 25
  replicate: 1
  slot: 0
- id: 13
  width_mm: 0.5
  direction: mountain
  markers:
  - 26
  - 27
  replicate: 1
  slot: 16
- id: 14
  width_mm: 1.0
  direction: valley
  markers:
  - 28
  - 29
  replicate: 1
  slot: 12
- id: 15
  width_mm: 1.0
  direction: mountain
  markers:
  - 30
  - 31
  replicate: 1
  slot: 19
- id: 16
  width_mm: 1.5
  direction: valley
  markers:
  - 32
  - 33
  replicate: 1
  slot: 13
- id: 17
  width_mm: 1.5
  direction: mountain
  markers:
  - 34
  - 35
  replicate: 1
  slot: 7
- id: 18
  width_mm: 2.0
  direction: valley
  markers:
  - 36
  - 37
  replicate: 1
  slot: 5
- id: 19
  width_mm: 2.0
  direction: mountain
  markers:
  - 38
  - 39
  replicate: 1
  slot: 17
- id: 20
  width_mm: 2.5
  direction: valley
  markers:
  - 40
  - 41
  replicate: 1
  slot: 14
- id: 21
  width_mm: 2.5
  direction: mountain
  markers:
  - 42
  - 43
  replicate: 1
  slot: 9
- id: 22
  width_mm: 3.0
  direction: valley
  markers:
  - 44
  - 45
  replicate: 1
  slot: 1
- id: 23
  width_mm: 3.0
  direction: mountain
  markers:
  - 46
  - 47
  replicate: 1
  slot: 15
records:
- hinge: 0
  angle_rad: 0.5828498588572992
  source: synthetic
  time: '2026-12-14T00:00:00Z'
  note: synthetic example, not a measurement
- hinge: 1
  angle_rad: -0.6765968320512747
  source: synthetic
  time: '2026-12-14T00:00:00Z'
  note: synthetic example, not a measurement
- hinge: 2
  angle_rad: 0.8532178193782275
  source: synthetic
  time: '2026-12-14T00:00:00Z'
  note: synthetic example, not a measurement
- hinge: 3
  angle_rad: -0.7018140023980529
  source: synthetic
  time: '2026-12-14T00:00:00Z'
  note: synthetic example, not a measurement
- hinge: 4
  angle_rad: 0.9024546731173233
  source: synthetic
  time: '2026-12-14T00:00:00Z'
  note: synthetic example, not a measurement
- hinge: 5
  angle_rad: -0.9773303405145923
  source: synthetic
  time: '2026-12-14T00:00:00Z'
  note: synthetic example, not a measurement
- hinge: 6
  angle_rad: 1.1207448759099075
  source: synthetic
  time: '2026-12-14T00:00:00Z'
  note: synthetic example, not a measurement
- hinge: 7
  angle_rad: -1.1364235927744326
  source: synthetic
  time: '2026-12-14T00:00:00Z'
  note: synthetic example, not a measurement
- hinge: 8
  angle_rad: 1.2593046903899783
  source: synthetic
  time: '2026-12-14T00:00:00Z'
  note: synthetic example, not a measurement
- hinge: 9
  angle_rad: -1.3500151362810675
  source: synthetic
  time: '2026-12-14T00:00:00Z'
  note: synthetic example, not a measurement
- hinge: 10
  angle_rad: 1.5113617231636367
  source: synthetic
  time: '2026-12-14T00:00:00Z'
  note: synthetic example, not a measurement
- hinge: 11
  angle_rad: -1.4740939918970495
  source: synthetic
  time: '2026-12-14T00:00:00Z'
  note: synthetic example, not a measurement
- hinge: 12
  angle_rad: 0.6963255109014618
  source: synthetic
  time: '2026-12-14T00:00:00Z'
  note: synthetic example, not a measurement
- hinge: 13
  angle_rad: -0.6617820312426144
  source: synthetic
  time: '2026-12-14T00:00:00Z'
  note: synthetic example, not a measurement
- hinge: 14
  angle_rad: 0.7589775178462365
  source: synthetic
  time: '2026-12-14T00:00:00Z'
  note: synthetic example, not a measurement
- hinge: 15
  angle_rad: -0.8232777118955383
  source: synthetic
  time: '2026-12-14T00:00:00Z'
  note: synthetic example, not a measurement
- hinge: 16
  angle_rad: 0.9204296570838963
  source: synthetic
  time: '2026-12-14T00:00:00Z'
  note: synthetic example, not a measurement
- hinge: 17
  angle_rad: -1.0166321828763984
  source: synthetic
  time: '2026-12-14T00:00:00Z'
  note: synthetic example, not a measurement
- hinge: 18
  angle_rad: 1.1346891847379175
  source: synthetic
  time: '2026-12-14T00:00:00Z'
  note: synthetic example, not a measurement
- hinge: 19
  angle_rad: -1.12762392860357
  source: synthetic
  time: '2026-12-14T00:00:00Z'
  note: synthetic example, not a measurement
- hinge: 20
  angle_rad: 1.2683165784190262
  source: synthetic
  time: '2026-12-14T00:00:00Z'
  note: synthetic example, not a measurement
- hinge: 21
  angle_rad: -1.3679820807956902
  source: synthetic
  time: '2026-12-14T00:00:00Z'
  note: synthetic example, not a measurement
- hinge: 22
  angle_rad: 1.4625454878970476
  source: synthetic
  time: '2026-12-14T00:00:00Z'
  note: synthetic example, not a measurement
- hinge: 23
  angle_rad: -1.448209440333625
  source: synthetic
  time: '2026-12-14T00:00:00Z'
  note: synthetic example, not a measurement
