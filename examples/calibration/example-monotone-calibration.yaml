# fab4d hinge calibration: alpha_rad = the straight segments through (knots_width_mm, knots_angle_rad), from (0, 0), non-decreasing
# angles in radians unless a key ends in _deg; lengths in mm
schema_version: 2
kind: fab4d-calibration
label: example monotone fit of three synthetic narrow-hinge runs (not a real calibration)
source: fit
model: monotone
formula: alpha_rad = the straight segments through (knots_width_mm, knots_angle_rad), from (0, 0), non-decreasing
knots_width_mm: [0.0, 0.05, 0.1, 0.2, 0.3, 0.5, 0.75, 1.0, 1.5, 2.5, 4.0, 6.0, 8.0]
knots_angle_rad: [0.0, 0.07772478168899027, 0.0817085051667011, 0.2483581684042063, 0.3388855170446366, 0.5003622181093244, 0.6069209755006405, 0.6831191354378384, 0.8833261267077978, 1.1836848805965865, 1.6564535240204588, 2.2883708836149745, 2.922471439460557]
knots_covariance:
- [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
- [0.0, 0.00042470625336457125, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
- [0.0, 0.0, 0.00042470625336457125, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
- [0.0, 0.0, 0.0, 0.00042470625336457125, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
- [0.0, 0.0, 0.0, 0.0, 0.00042470625336457125, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
- [0.0, 0.0, 0.0, 0.0, 0.0, 0.00042470625336457125, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
- [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.00042470625336457125, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
- [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.00042470625336457125, 0.0, 0.0, 0.0, 0.0, 0.0]
- [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.00042470625336457125, 0.0, 0.0, 0.0, 0.0]
- [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.00042470625336457125, 0.0, 0.0, 0.0]
- [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.00042470625336457125, 0.0, 0.0]
- [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.00042470625336457125, 0.0]
- [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.00042470625336457125]
sigma_within_rad: 0.050480070524786584
sigma_between_rad: 0.0
dof: 60
r2: 0.9971801324239391
n_points: 72
h_mm: 0.3
h_measures: 'h: thickness of the active layer, the pre-strained polystyrene (Shrinky-Dinks) film as printed on, before baking'
d_mm: 0.3
d_measures: 'd: thickness of the passive layer, the cured resin that bends with the hinge (the constraining layer over the hinge gap, one side)'
range_width_mm: [0.05, 8.0]
range_angle_deg: [4.453301954354845, 167.4452792286124]
rigid_below_deg: 3.0
materials: {film: null, resin: null, exposure_s: null, oven_temp_c: null, oven_time_s: null}
runs: [example-narrow-run1.yaml, example-narrow-run2.yaml, example-narrow-run3.yaml]
date: '2026-12-21T14:43:41Z'
notes: 72 hinges used, 0 flagged outliers (excluded); widths measured for 0 of them, designed otherwise
