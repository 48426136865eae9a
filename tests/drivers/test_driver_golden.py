"""Golden G-code transcripts: a behaviour change of the client shows up in review as a diff of these files.

Regenerate with ``FAB_UPDATE_GOLDEN=1 pytest tests/drivers/test_golden.py`` and read the diff before committing.
"""

import os
import pathlib

import pytest

sim = pytest.importorskip("sim")

from drivers.options import Connection, Operator, RunOptions  # noqa: E402
from drivers.session import print_job  # noqa: E402
from driver_jobs import make_job  # noqa: E402

GOLDEN = pathlib.Path(__file__).parent / "golden"


@pytest.mark.parametrize("name, faults, seed", [
    ("clean", "", 0),
    ("faults", "checksum@12,lost_ok@17,resend_no_ok@23,busy@9", 0),
])
def test_dry_run_transcript(tmp_path, name, faults, seed):
    job = make_job(tmp_path / "job", layers=2, exposure_s=2.0)
    printer = sim.Simulator(faults=faults, seed=seed)
    url = sim.open_url(printer, name=f"golden-{name}")
    try:
        print_job(job, RunOptions(printer.clock, Connection(url), "record:@run", Operator(yes=True)),
                  run_dir=tmp_path / "run")
    finally:
        sim.forget(url)
    got = (tmp_path / "run" / "serial.log").read_text()
    path = GOLDEN / f"dry_run_{name}.serial.log"
    if os.environ.get("FAB_UPDATE_GOLDEN"):
        path.write_text(got)
    assert got == path.read_text()
