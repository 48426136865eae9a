"""design: from a freeform triangle mesh to a flattenable surface, its 2D pattern and every hinge's fold angle.

Geometry only (numpy, scipy; trimesh at the I/O edge). Imports nothing from the other packages of this project.
"""
