# fab4d calibration run: written by `fab calibrate plan`, grown by `record` and `measure`.
# angles: angle_rad (radians) or angle_deg (degrees); lengths in mm; + = valley seen from the front
schema_version: 1
kind: fab4d-calibration-run
run_id: example-narrow-run-2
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
  slot: 0
- id: 1
  width_mm: 0.05
  direction: mountain
  markers:
  - 2
  - 3
  replicate: 0
  slot: 12
- id: 2
  width_mm: 0.1
  direction: valley
  markers:
  - 4
  - 5
  replicate: 0
  slot: 18
- id: 3
  width_mm: 0.1
  direction: mountain
  markers:
  - 6
  - 7
  replicate: 0
  slot: 15
- id: 4
  width_mm: 0.2
  direction: valley
  markers:
  - 8
  - 9
  replicate: 0
  slot: 1
- id: 5
  width_mm: 0.2
  direction: mountain
  markers:
  - 10
  - 11
  replicate: 0
  slot: 7
- id: 6
  width_mm: 0.3
  direction: valley
  markers:
  - 12
  - 13
  replicate: 0
  slot: 16
- id: 7
  width_mm: 0.3
  direction: mountain
  markers:
  - 14
  - 15
  replicate: 0
  slot: 3
- id: 8
  width_mm: 0.5
  direction: valley
  markers:
  - 16
  - 17
  replicate: 0
  slot: 19
- id: 9
  width_mm: 0.5
  direction: mountain
  markers:
  - 18
  - 19
  replicate: 0
  slot: 5
- id: 10
  width_mm: 0.75
  direction: valley
  markers:
  - 20
  - 21
  replicate: 0
  slot: 14
- id: 11
  width_mm: 0.75
  direction: mountain
  markers:
  - 22
  - 23
  replicate: 0
  slot: 21
- id: 12
  width_mm: 1.0
  direction: valley
  markers:
  - 24
  - 25
  replicate: 0
  slot: 17
- id: 13
  width_mm: 1.0
  direction: mountain
  markers:
  - 26
  - 27
  replicate: 0
  slot: 8
- id: 14
  width_mm: 1.5
  direction: valley
  markers:
  - 28
  - 29
  replicate: 0
  slot: 9
- id: 15
  width_mm: 1.5
  direction: mountain
  markers:
  - 30
  - 31
  replicate: 0
  slot: 10
- id: 16
  width_mm: 2.5
  direction: valley
  markers:
  - 32
  - 33
  replicate: 0
  slot: 2
- id: 17
  width_mm: 2.5
  direction: mountain
  markers:
  - 34
  - 35
  replicate: 0
  slot: 13
- id: 18
  width_mm: 4.0
  direction: valley
  markers:
  - 36
  - 37
  replicate: 0
  slot: 23
- id: 19
  width_mm: 4.0
  direction: mountain
  markers:
  - 38
  - 39
  replicate: 0
  slot: 11
- id: 20
  width_mm: 6.0
  direction: valley
  markers:
  - 40
  - 41
  replicate: 0
  slot: 6
- id: 21
  width_mm: 6.0
  direction: mountain
  markers:
  - 42
  - 43
  replicate: 0
  slot: 22
- id: 22
  width_mm: 8.0
  direction: valley
  markers:
  - 44
  - 45
  replicate: 0
  slot: 20
- id: 23
  width_mm: 8.0
  direction: mountain
  markers:
  - 46
  - 47
  replicate: 0
  slot: 4
records:
- hinge: 0
  angle_rad: 0.0847009469106649
  source: synthetic
  time: ''
- hinge: 1
  angle_rad: -0.1372832366091441
  source: synthetic
  time: ''
- hinge: 2
  angle_rad: 0.11082850590996601
  source: synthetic
  time: ''
- hinge: 3
  angle_rad: -0.0883231950781802
  source: synthetic
  time: ''
- hinge: 4
  angle_rad: 0.2037120973539201
  source: synthetic
  time: ''
- hinge: 5
  angle_rad: -0.20552789730426443
  source: synthetic
  time: ''
- hinge: 6
  angle_rad: 0.27342022729595045
  source: synthetic
  time: ''
- hinge: 7
  angle_rad: -0.3005514879190158
  source: synthetic
  time: ''
- hinge: 8
  angle_rad: 0.5532494457362995
  source: synthetic
  time: ''
- hinge: 9
  angle_rad: -0.454468474391489
  source: synthetic
  time: ''
- hinge: 10
  angle_rad: 0.6213483956596285
  source: synthetic
  time: ''
- hinge: 11
  angle_rad: -0.5441698511052813
  source: synthetic
  time: ''
- hinge: 12
  angle_rad: 0.713761775980736
  source: synthetic
  time: ''
- hinge: 13
  angle_rad: -0.613731788885764
  source: synthetic
  time: ''
- hinge: 14
  angle_rad: 0.8354452586191795
  source: synthetic
  time: ''
- hinge: 15
  angle_rad: -0.9900794140337306
  source: synthetic
  time: ''
- hinge: 16
  angle_rad: 1.1542367927743078
  source: synthetic
  time: ''
- hinge: 17
  angle_rad: -1.2434028408239377
  source: synthetic
  time: ''
- hinge: 18
  angle_rad: 1.6736878676388296
  source: synthetic
  time: ''
- hinge: 19
  angle_rad: -1.641850972800505
  source: synthetic
  time: ''
- hinge: 20
  angle_rad: 2.235717735409899
  source: synthetic
  time: ''
- hinge: 21
  angle_rad: -2.3372443872608786
  source: synthetic
  time: ''
- hinge: 22
  angle_rad: 2.880574193378465
  source: synthetic
  time: ''
- hinge: 23
  angle_rad: -2.9698377282581343
  source: synthetic
  time: ''
