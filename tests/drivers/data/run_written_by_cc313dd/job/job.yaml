schema_version: 1
name: old_journal
created_utc: '2026-12-14T04:00:00Z'
software_version: 0.1.0
projector:
  width_px: 32
  height_px: 16
  pitch_x_um: 50.0
  pitch_y_um: 50.0
  mirror_x: false
  mirror_y: false
z_stage:
  min_um: 0
  max_um: 150000
  feed_mm_min: 60.0
  home_gcode: G28 Z
light:
  mode: gcode
  on_gcode: M106 S255
  off_gcode: M107
serial:
  baud: 115200
limits:
  max_exposure_s: 120.0
layers:
- index: 0
  name: layer_000
  side: front
  kind: constraining
  z_um: 50
  exposure_s: 3.0
  mask: masks/0000.png
  mask_sha256: 667cedf14b61add561eb93f534d3e59e05bb260df77b7c3c5c461b96c80f7848
  home_before: true
  operator_step: Place the film on the build plate, front side down.
- index: 1
  name: layer_001
  side: front
  kind: body
  z_um: 100
  exposure_s: 2.0
  mask: masks/0001.png
  mask_sha256: 8fb9a685a63942c992e7e97990eb63a32ebfef40444a038876bdf0557a5512fa
  home_before: false
  operator_step: null
- index: 2
  name: layer_002
  side: back
  kind: body
  z_um: 150
  exposure_s: 2.0
  mask: masks/0002.png
  mask_sha256: 790a188366c4c5f2a9bb1a55fe0ae8c4accba514558cce4a1979c3e023cb63fb
  home_before: true
  operator_step: 'Flip the film: back side down.'
- index: 3
  name: layer_003
  side: back
  kind: constraining
  z_um: 200
  exposure_s: 1.5
  mask: masks/0003.png
  mask_sha256: da7b0ff074f6bf056a412259828c93310f4505dde5ec6e129f5107149bc8d0a4
  home_before: false
  operator_step: null
hinges:
- id: 0
  v0: 3
  v1: 7
  angle_rad: 0.61
  width_mm: 1.45
  realized_width_mm: 1.45
  realized_angle_rad: 0.61
  fold: valley
