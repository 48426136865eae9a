"""The five packages import in one direction only: design, calibration, drivers and sim import nothing from
each other (nor from fab); fab is the only package that combines them. drivers also stays free of the heavy
geometry and vision stacks, so it runs on a printer's small host."""

import ast
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
LEAVES = ("design", "calibration", "drivers", "sim")
PROJECT = set(LEAVES) | {"fab"}
FORBIDDEN_THIRD_PARTY = {"drivers": {"scipy", "trimesh", "cv2"}, "sim": {"scipy", "trimesh", "cv2"}}


def imported_top_levels(path: pathlib.Path):
    tree = ast.parse(path.read_text(), filename=str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name.split(".")[0]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            yield node.lineno, node.module.split(".")[0]


@pytest.mark.parametrize("package", LEAVES)
def test_leaf_packages_import_no_other_project_package(package):
    offenders = []
    for path in (ROOT / package).rglob("*.py"):
        for lineno, top in imported_top_levels(path):
            if top in PROJECT - {package} or top in FORBIDDEN_THIRD_PARTY.get(package, set()):
                offenders.append(f"{path.relative_to(ROOT)}:{lineno} imports {top}")
    assert offenders == []


def test_the_checker_sees_a_cross_import(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text("import os\nfrom calibration.law import Law\nimport design.mesh_io as m\n")
    assert [t for _, t in imported_top_levels(bad)] == ["os", "calibration", "design"]


def test_every_package_is_importable():
    import importlib

    for package in sorted(PROJECT):
        assert importlib.import_module(package).__doc__


# fab wires the packages; the geometry it uses is design's (design.topology, design.hausdorff, design.obj,
# design.bundle): a function or class of these names defined under fab is a copy of it
DESIGN_ONLY_NAMES = {"hausdorff", "grid_hausdorff", "sample_surface", "surface_points", "grid_samples", "edge_map",
                     "topology", "boundary_loops", "read_obj", "write_obj", "parse_obj", "fold_angles",
                     "dihedral_angles", "EdgeMap", "Topology"}


def own_geometry(path: pathlib.Path):
    """(line, name) of each function or class defined in ``path`` whose name is one of design's geometry."""
    tree = ast.parse(path.read_text(), filename=str(path))
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)) and node.name in DESIGN_ONLY_NAMES:
            yield node.lineno, node.name


def test_fab_defines_no_geometry_of_its_own():
    offenders = [f"{p.relative_to(ROOT)}:{line} defines {name}" for p in sorted((ROOT / "fab").rglob("*.py"))
                 for line, name in own_geometry(p)]
    assert offenders == []


def test_the_checker_sees_a_copy_of_the_geometry(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text("class EdgeMap:\n    pass\n\n\ndef helper():\n    def hausdorff(a, b):\n        return 0\n"
                   "    return hausdorff\n\n\ndef read_obj_lines(path):\n    return []\n")
    assert list(own_geometry(bad)) == [(1, "EdgeMap"), (6, "hausdorff")]
