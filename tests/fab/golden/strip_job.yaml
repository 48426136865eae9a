schema_version: 1
name: strip
created_utc: '2026-12-14T04:00:00Z'
software_version: <version>
projector:
  width_px: 1920
  height_px: 1080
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
  name: body_front_000
  side: front
  kind: body
  z_um: 350
  exposure_s: 12.0
  mask: masks/body_front.png
  mask_sha256: <sha256>
  home_before: true
  operator_step: Place the film on the build plate, front side down, its cut outline (cut.svg, OUTLINE) on the plate's marks.
- index: 1
  name: body_front_001
  side: front
  kind: body
  z_um: 400
  exposure_s: 6.0
  mask: masks/body_front.png
  mask_sha256: <sha256>
  home_before: false
  operator_step: null
- index: 2
  name: body_front_002
  side: front
  kind: body
  z_um: 450
  exposure_s: 6.0
  mask: masks/body_front.png
  mask_sha256: <sha256>
  home_before: false
  operator_step: null
- index: 3
  name: body_front_003
  side: front
  kind: body
  z_um: 500
  exposure_s: 6.0
  mask: masks/body_front.png
  mask_sha256: <sha256>
  home_before: false
  operator_step: null
- index: 4
  name: body_front_004
  side: front
  kind: body
  z_um: 550
  exposure_s: 6.0
  mask: masks/body_front.png
  mask_sha256: <sha256>
  home_before: false
  operator_step: null
- index: 5
  name: body_front_005
  side: front
  kind: body
  z_um: 600
  exposure_s: 6.0
  mask: masks/body_front.png
  mask_sha256: <sha256>
  home_before: false
  operator_step: null
- index: 6
  name: constraining_front_000
  side: front
  kind: constraining
  z_um: 650
  exposure_s: 6.0
  mask: masks/constraining_front.png
  mask_sha256: <sha256>
  home_before: false
  operator_step: null
- index: 7
  name: constraining_front_001
  side: front
  kind: constraining
  z_um: 700
  exposure_s: 6.0
  mask: masks/constraining_front.png
  mask_sha256: <sha256>
  home_before: false
  operator_step: null
- index: 8
  name: body_back_000
  side: back
  kind: body
  z_um: 750
  exposure_s: 12.0
  mask: masks/body_back.png
  mask_sha256: <sha256>
  home_before: true
  operator_step: 'Remove the plate, turn the film over left-right (about its vertical axis), back side down, its outline on
    the same marks (the outline is centred on the flip axis): the back fiducials must cure on top of the front ones.'
- index: 9
  name: body_back_001
  side: back
  kind: body
  z_um: 800
  exposure_s: 6.0
  mask: masks/body_back.png
  mask_sha256: <sha256>
  home_before: false
  operator_step: null
- index: 10
  name: body_back_002
  side: back
  kind: body
  z_um: 850
  exposure_s: 6.0
  mask: masks/body_back.png
  mask_sha256: <sha256>
  home_before: false
  operator_step: null
- index: 11
  name: body_back_003
  side: back
  kind: body
  z_um: 900
  exposure_s: 6.0
  mask: masks/body_back.png
  mask_sha256: <sha256>
  home_before: false
  operator_step: null
- index: 12
  name: body_back_004
  side: back
  kind: body
  z_um: 950
  exposure_s: 6.0
  mask: masks/body_back.png
  mask_sha256: <sha256>
  home_before: false
  operator_step: null
- index: 13
  name: body_back_005
  side: back
  kind: body
  z_um: 1000
  exposure_s: 6.0
  mask: masks/body_back.png
  mask_sha256: <sha256>
  home_before: false
  operator_step: null
- index: 14
  name: constraining_back_000
  side: back
  kind: constraining
  z_um: 1050
  exposure_s: 6.0
  mask: masks/constraining_back.png
  mask_sha256: <sha256>
  home_before: false
  operator_step: null
- index: 15
  name: constraining_back_001
  side: back
  kind: constraining
  z_um: 1100
  exposure_s: 6.0
  mask: masks/constraining_back.png
  mask_sha256: <sha256>
  home_before: false
  operator_step: null
hinges:
- {id: 0, v0: 6, v1: 0, angle_rad: 0.0, width_mm: 0.0, realized_width_mm: 0.0, realized_angle_rad: 0.0, fold: flat}
- {id: 1, v0: 1, v1: 6, angle_rad: 0.872665, width_mm: 1.237994, realized_width_mm: 1.25, realized_angle_rad: 0.876667, fold: valley}
- {id: 2, v0: 7, v1: 1, angle_rad: 0.0, width_mm: 0.0, realized_width_mm: 0.0, realized_angle_rad: 0.0, fold: flat}
- {id: 3, v0: 2, v1: 7, angle_rad: -1.047198, width_mm: 1.761593, realized_width_mm: 1.75, realized_angle_rad: -1.043333, fold: mountain}
- {id: 4, v0: 8, v1: 2, angle_rad: 0.0, width_mm: 0.0, realized_width_mm: 0.0, realized_angle_rad: 0.0, fold: flat}
- {id: 5, v0: 3, v1: 8, angle_rad: 1.22173, width_mm: 2.285191, realized_width_mm: 2.3, realized_angle_rad: 1.226667, fold: valley}
- {id: 6, v0: 9, v1: 3, angle_rad: 0.0, width_mm: 0.0, realized_width_mm: 0.0, realized_angle_rad: 0.0, fold: flat}
