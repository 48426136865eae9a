# fab4d hinge calibration: alpha_rad = a_rad + b * sqrt(h_mm / d_mm**3) * width_mm
# angles in radians unless a key ends in _deg; lengths in mm
schema_version: 1
kind: fab4d-calibration
label: example fit of two synthetic runs (not a real calibration)
source: fit
model: alpha_rad = a_rad + b * sqrt(h_mm / d_mm**3) * width_mm
a_rad: 0.4662588114840034
b: 0.09964687913990973
covariance:
- - 0.00018015644285075523
  - -2.49447382408738e-05
- - -2.49447382408738e-05
  - 4.276240841292652e-06
sigma_within_rad: 0.0407796830467279
sigma_between_rad: 0.0
dof: 46
r2: 0.9805744572450218
n_points: 48
h_mm: 0.3
h_measures: 'h: thickness of the active layer, the pre-strained polystyrene (Shrinky-Dinks)
  film as printed on, before baking'
d_mm: 0.3
d_measures: 'd: thickness of the passive layer, the cured resin that bends with the
  hinge (the constraining layer over the hinge gap, one side)'
range_width_mm:
- 0.5
- 3.0
range_angle_deg:
- 36.23023808609766
- 83.80811822248957
rigid_below_deg: 3.0
materials:
  film: null
  resin: null
  exposure_s: null
  oven_temp_c: null
  oven_time_s: null
runs:
- example-run1.yaml
- example-run2.yaml
date: '2026-12-14T04:17:08Z'
notes: 48 hinges used, 0 flagged outliers (excluded); widths measured for 0 of them,
  designed otherwise
