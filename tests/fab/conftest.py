import pathlib
import sys

import pytest

sys.path.insert(0, str(pathlib.Path(__file__).parent))

ROOT = pathlib.Path(__file__).resolve().parents[2]
EXAMPLE_PRINTER = ROOT / "examples" / "printer.yaml"


@pytest.fixture
def small_printer(tmp_path):
    """The example profile at 1920x1080 and 50 um (so tests stay quick)."""
    import yaml

    d = yaml.safe_load(EXAMPLE_PRINTER.read_text())
    d["projector"].update(width_px=1920, height_px=1080)
    d["build_area"].update(width_mm=96.0, height_mm=54.0)
    p = tmp_path / "printer.yaml"
    p.write_text(yaml.safe_dump(d))
    return p, d
