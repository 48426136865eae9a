# fab4d calibration run: written by `fab calibrate plan`, grown by `record` and `measure`.
# angles: angle_rad (radians) or angle_deg (degrees); lengths in mm; + = valley seen from the front
schema_version: 1
kind: fab4d-calibration-run
run_id: example-narrow-run-1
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
  slot: 19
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
  slot: 20
- id: 3
  width_mm: 0.1
  direction: mountain
  markers:
  - 6
  - 7
  replicate: 0
  slot: 9
- id: 4
  width_mm: 0.2
  direction: valley
  markers:
  - 8
  - 9
  replicate: 0
  slot: 3
- id: 5
  width_mm: 0.2
  direction: mountain
  markers:
  - 10
  - 11
  replicate: 0
  slot: 15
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
  slot: 0
- id: 8
  width_mm: 0.5
  direction: valley
  markers:
  - 16
  - 17
  replicate: 0
  slot: 22
- id: 9
  width_mm: 0.5
  direction: mountain
  markers:
  - 18
  - 19
  replicate: 0
  slot: 11
- id: 10
  width_mm: 0.75
  direction: valley
  markers:
  - 20
  - 21
  replicate: 0
  slot: 13
- id: 11
  width_mm: 0.75
  direction: mountain
  markers:
  - 22
  - 23
  replicate: 0
  slot: 1
- id: 12
  width_mm: 1.0
  direction: valley
  markers:
  - 24
  - 25
  replicate: 0
  slot: 6
- id: 13
  width_mm: 1.0
  direction: mountain
  markers:
  - 26
  - 27
  replicate: 0
  slot: 2
- id: 14
  width_mm: 1.5
  direction: valley
  markers:
  - 28
  - 29
  replicate: 0
  slot: 14
- id: 15
  width_mm: 1.5
  direction: mountain
  markers:
  - 30
  - 31
  replicate: 0
  slot: 18
- id: 16
  width_mm: 2.5
  direction: valley
  markers:
  - 32
  - 33
  replicate: 0
  slot: 17
- id: 17
  width_mm: 2.5
  direction: mountain
  markers:
  - 34
  - 35
  replicate: 0
  slot: 8
- id: 18
  width_mm: 4.0
  direction: valley
  markers:
  - 36
  - 37
  replicate: 0
  slot: 21
- id: 19
  width_mm: 4.0
  direction: mountain
  markers:
  - 38
  - 39
  replicate: 0
  slot: 5
- id: 20
  width_mm: 6.0
  direction: valley
  markers:
  - 40
  - 41
  replicate: 0
  slot: 23
- id: 21
  width_mm: 6.0
  direction: mountain
  markers:
  - 42
  - 43
  replicate: 0
  slot: 7
- id: 22
  width_mm: 8.0
  direction: valley
  markers:
  - 44
  - 45
  replicate: 0
  slot: 4
- id: 23
  width_mm: 8.0
  direction: mountain
  markers:
  - 46
  - 47
  replicate: 0
  slot: 10
records:
- hinge: 0
  angle_rad: 0.0945909685043794
  source: synthetic
  time: ''
- hinge: 1
  angle_rad: -0.059052069525320834
  source: synthetic
  time: ''
- hinge: 2
  angle_rad: 0.06399852033744895
  source: synthetic
  time: ''
- hinge: 3
  angle_rad: -0.11097305128900035
  source: synthetic
  time: ''
- hinge: 4
  angle_rad: 0.2866518939145189
  source: synthetic
  time: ''
- hinge: 5
  angle_rad: -0.240108969552672
  source: synthetic
  time: ''
- hinge: 6
  angle_rad: 0.3366094600267899
  source: synthetic
  time: ''
- hinge: 7
  angle_rad: -0.37800357902435333
  source: synthetic
  time: ''
- hinge: 8
  angle_rad: 0.5771150760198991
  source: synthetic
  time: ''
- hinge: 9
  angle_rad: -0.4442362323240418
  source: synthetic
  time: ''
- hinge: 10
  angle_rad: 0.6745227013065991
  source: synthetic
  time: ''
- hinge: 11
  angle_rad: -0.5395274393160397
  source: synthetic
  time: ''
- hinge: 12
  angle_rad: 0.710085186748449
  source: synthetic
  time: ''
- hinge: 13
  angle_rad: -0.6396869574017777
  source: synthetic
  time: ''
- hinge: 14
  angle_rad: 0.9388387043801523
  source: synthetic
  time: ''
- hinge: 15
  angle_rad: -0.9117406253147771
  source: synthetic
  time: ''
- hinge: 16
  angle_rad: 1.2403762134141054
  source: synthetic
  time: ''
- hinge: 17
  angle_rad: -1.134439094324107
  source: synthetic
  time: ''
- hinge: 18
  angle_rad: 1.681748994138593
  source: synthetic
  time: ''
- hinge: 19
  angle_rad: -1.6187303024194541
  source: synthetic
  time: ''
- hinge: 20
  angle_rad: 2.241957817296634
  source: synthetic
  time: ''
- hinge: 21
  angle_rad: -2.2924286756430456
  source: synthetic
  time: ''
- hinge: 22
  angle_rad: 2.931811313215736
  source: synthetic
  time: ''
- hinge: 23
  angle_rad: -2.8966098745001765
  source: synthetic
  time: ''
