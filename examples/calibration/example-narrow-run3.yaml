# fab4d calibration run: written by `fab calibrate plan`, grown by `record` and `measure`.
# angles: angle_rad (radians) or angle_deg (degrees); lengths in mm; + = valley seen from the front
schema_version: 1
kind: fab4d-calibration-run
run_id: example-narrow-run-3
created: ''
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
notes: 'synthetic example (angles drawn from tests/calibration/synthetic_lab.py''s
  smooth law, seed 2026, plus noise): a lab whose coupons measure hinges from one
  pixel (0.05 mm) to 8 mm'
hinges:
- id: 0
  width_mm: 0.05
  direction: valley
  markers:
  - 0
  - 1
  replicate: 0
  slot: 8
- id: 1
  width_mm: 0.05
  direction: mountain
  markers:
  - 2
  - 3
  replicate: 0
  slot: 0
- id: 2
  width_mm: 0.1
  direction: valley
  markers:
  - 4
  - 5
  replicate: 0
  slot: 5
- id: 3
  width_mm: 0.1
  direction: mountain
  markers:
  - 6
  - 7
  replicate: 0
  slot: 4
- id: 4
  width_mm: 0.2
  direction: valley
  markers:
  - 8
  - 9
  replicate: 0
  slot: 16
- id: 5
  width_mm: 0.2
  direction: mountain
  markers:
  - 10
  - 11
  replicate: 0
  slot: 21
- id: 6
  width_mm: 0.3
  direction: valley
  markers:
  - 12
  - 13
  replicate: 0
  slot: 18
- id: 7
  width_mm: 0.3
  direction: mountain
  markers:
  - 14
  - 15
  replicate: 0
  slot: 15
- id: 8
  width_mm: 0.5
  direction: valley
  markers:
  - 16
  - 17
  replicate: 0
  slot: 11
- id: 9
  width_mm: 0.5
  direction: mountain
  markers:
  - 18
  - 19
  replicate: 0
  slot: 13
- id: 10
  width_mm: 0.75
  direction: valley
  markers:
  - 20
  - 21
  replicate: 0
  slot: 10
- id: 11
  width_mm: 0.75
  direction: mountain
  markers:
  - 22
  - 23
  replicate: 0
  slot: 23
- id: 12
  width_mm: 1.0
  direction: valley
  markers:
  - 24
  - 25
  replicate: 0
  slot: 2
- id: 13
  width_mm: 1.0
  direction: mountain
  markers:
  - 26
  - 27
  replicate: 0
  slot: 22
- id: 14
  width_mm: 1.5
  direction: valley
  markers:
  - 28
  - 29
  replicate: 0
  slot: 20
- id: 15
  width_mm: 1.5
  direction: mountain
  markers:
  - 30
  - 31
  replicate: 0
  slot: 9
- id: 16
  width_mm: 2.5
  direction: valley
  markers:
  - 32
  - 33
  replicate: 0
  slot: 14
- id: 17
  width_mm: 2.5
  direction: mountain
  markers:
  - 34
  - 35
  replicate: 0
  slot: 3
- id: 18
  width_mm: 4.0
  direction: valley
  markers:
  - 36
  - 37
  replicate: 0
  slot: 12
- id: 19
  width_mm: 4.0
  direction: mountain
  markers:
  - 38
  - 39
  replicate: 0
  slot: 7
- id: 20
  width_mm: 6.0
  direction: valley
  markers:
  - 40
  - 41
  replicate: 0
  slot: 17
- id: 21
  width_mm: 6.0
  direction: mountain
  markers:
  - 42
  - 43
  replicate: 0
  slot: 19
- id: 22
  width_mm: 8.0
  direction: valley
  markers:
  - 44
  - 45
  replicate: 0
  slot: 1
- id: 23
  width_mm: 8.0
  direction: mountain
  markers:
  - 46
  - 47
  replicate: 0
  slot: 6
records:
- hinge: 0
  angle_rad: 0.07975494969431118
  source: synthetic
  time: ''
- hinge: 1
  angle_rad: -0.010966518890121221
  source: synthetic
  time: ''
- hinge: 2
  angle_rad: 0.0818978755142416
  source: synthetic
  time: ''
- hinge: 3
  angle_rad: -0.034229882871369396
  source: synthetic
  time: ''
- hinge: 4
  angle_rad: 0.2515339507121355
  source: synthetic
  time: ''
- hinge: 5
  angle_rad: -0.3026142015877268
  source: synthetic
  time: ''
- hinge: 6
  angle_rad: 0.32646635861268003
  source: synthetic
  time: ''
- hinge: 7
  angle_rad: -0.4182619893890306
  source: synthetic
  time: ''
- hinge: 8
  angle_rad: 0.492685144720259
  source: synthetic
  time: ''
- hinge: 9
  angle_rad: -0.48041893546395764
  source: synthetic
  time: ''
- hinge: 10
  angle_rad: 0.6317608931129332
  source: synthetic
  time: ''
- hinge: 11
  angle_rad: -0.6301965725033611
  source: synthetic
  time: ''
- hinge: 12
  angle_rad: 0.7617691658646233
  source: synthetic
  time: ''
- hinge: 13
  angle_rad: -0.6596799377456809
  source: synthetic
  time: ''
- hinge: 14
  angle_rad: 0.749021330499
  source: synthetic
  time: ''
- hinge: 15
  angle_rad: -0.8748314273999475
  source: synthetic
  time: ''
- hinge: 16
  angle_rad: 1.1495250506270422
  source: synthetic
  time: ''
- hinge: 17
  angle_rad: -1.1801292916160186
  source: synthetic
  time: ''
- hinge: 18
  angle_rad: 1.7337951071923283
  source: synthetic
  time: ''
- hinge: 19
  angle_rad: -1.5889078999330417
  source: synthetic
  time: ''
- hinge: 20
  angle_rad: 2.3066979360858353
  source: synthetic
  time: ''
- hinge: 21
  angle_rad: -2.3161787499935547
  source: synthetic
  time: ''
- hinge: 22
  angle_rad: 2.9107773351018755
  source: synthetic
  time: ''
- hinge: 23
  angle_rad: -2.9452181923089538
  source: synthetic
  time: ''
