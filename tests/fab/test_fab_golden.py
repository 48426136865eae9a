"""Golden job.yaml for a small strip: a change in Z, exposures, steps or the hinge table shows up in review.

Mask hashes are masked out (they depend on the PNG encoder's version); regenerate with FAB_UPDATE_GOLDEN=1.
"""

import datetime as dt
import os
import pathlib
import re

from fab.pipeline import PlanOptions, plan_job
from synth import make_bundle, strip, strip_angles

GOLDEN = pathlib.Path(__file__).parent / "golden" / "strip_job.yaml"


def test_job_yaml_matches_golden(tmp_path, small_printer):
    P, F = strip(4, 10.0)
    make_bundle(tmp_path / "strip", P, F, strip_angles(P))
    now = dt.datetime(2026, 12, 14, 4, 0, 0, tzinfo=dt.timezone.utc)
    plan_job(tmp_path / "strip", tmp_path / "job", PlanOptions(printer=small_printer[0]), now=now)
    text = re.sub(r'mask_sha256: \w+', "mask_sha256: <sha256>", (tmp_path / "job" / "job.yaml").read_text())
    text = re.sub(r"software_version: .*", "software_version: <version>", text)
    if os.environ.get("FAB_UPDATE_GOLDEN"):
        GOLDEN.write_text(text)
    assert text == GOLDEN.read_text()
