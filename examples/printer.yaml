# yaml-language-server: $schema=../docs/printer-profile.schema.json
# An example printer profile for `fab plan --printer examples/printer.yaml`.
# Lengths carry their unit in the key; Z and layer thicknesses are integer micrometres.
name: mip-sl-4k
projector:
  width_px: 3840
  height_px: 2160
  pitch_x_um: 50.0          # measured at the build plane, not nominal
  pitch_y_um: 50.0
  orientation: landscape    # landscape | portrait (written to .sl1 display_orientation)
  mirror_x: false           # the optics mirror the image: masks are mirrored before writing
  mirror_y: false
build_area:
  width_mm: 192.0           # the plate; the usable area is this within the projected image
  height_mm: 108.0
  edge_margin_mm: 2.0
flip_axis: vertical         # the film is flipped about the image's vertical centre line (columns mirror)
stack:                      # the paper's five layers, in print order around the film
  body_front:         {thickness_um: 300, slice_um: 50, exposure_s: 6.0, exposure_first_s: 12.0}
  constraining_front: {thickness_um: 100, slice_um: 50, exposure_s: 6.0}
  film:               {thickness_um: 300}   # pre-strained polystyrene (h in the calibration law)
  body_back:          {thickness_um: 300, slice_um: 50, exposure_s: 6.0, exposure_first_s: 12.0}
  constraining_back:  {thickness_um: 100, slice_um: 50, exposure_s: 6.0}
masks:
  supersample: 4            # anti-aliasing: area coverage on a 4x finer canvas
  constraining_margin_mm: 0.3   # a constraining strip is the gap plus this much on each side
  fiducial_diameter_mm: 2.0
  fiducial_inset_mm: 3.0    # fiducials sit this far outside the pattern's box
  film_margin_mm: 6.0       # the film piece's outline lies this far outside the pattern's box
  min_panel_inradius_mm: 0.3   # solid material beside the hinge gaps of a panel designed for this printer
  max_fold_deg: 150.0         # the largest fold a design may ask of a hinge (panel thickness)
  cut_clearance_mm: 0.2     # bare film between the panels on the two sides of a cut (a closed slit: one line)
z_stage:
  min_um: 0
  max_um: 150000
  feed_mm_min: 60.0
  home_gcode: "G28 Z"
light:
  mode: gcode
  on_gcode: "M106 S255"
  off_gcode: "M107"
serial:
  baud: 115200
limits:
  max_exposure_s: 120.0
sl1:                        # the .sl1 archives (docs/fabrication.md); printerModel is this profile's name, as
  printer_profile: fab4d-mip-sl-4k  # these images are not a Prusa SL1's (printer_model: to name another)
  material_name: clear-resin
