"""The dry run's dose accounting, on hand-made ledgers and frame records: a dose is light on x mask shown."""

import pytest

from fab.dry_run import doses, frame_doses
from sim import Ledger, LightInterval


def frame(sha, start, end, kind="frame"):
    return {"kind": kind, "sha256": sha, "start_s": start, "end_s": end}


def test_a_dose_is_the_overlap_of_the_light_and_a_layer_frame():
    lights = [LightInterval(t_on=1.0, t_off=4.0, power=255, z_on_um=50, z_off_um=50, moved=False)]
    frames = [frame("a", 0.0, 2.0), frame("", 2.0, 3.0, kind="black"), frame("b", 3.0, 5.0)]
    got = doses(lights, frames)
    assert [(d["sha256"], d["z_um"], d["moved"]) for d in got] == [("a", 50, False), ("b", 50, False)]
    assert [d["seconds"] for d in got] == pytest.approx([1.0, 1.0])  # 1..2 and 3..4; the black frame gives none


def test_a_light_left_on_and_a_frame_left_shown_overlap_to_the_end():
    lights = [LightInterval(t_on=2.0, t_off=None, power=255, z_on_um=100, z_off_um=None, moved=True)]
    got = doses(lights, [frame("a", 0.0, None)])
    assert len(got) == 1 and got[0]["seconds"] == float("inf") and got[0]["moved"]


def test_light_behind_black_gives_no_dose():
    lights = [LightInterval(t_on=0.0, t_off=10.0, power=255, z_on_um=50, z_off_um=50, moved=False)]
    assert doses(lights, [frame("", 0.0, 10.0, kind="black")]) == []


def test_where_the_image_is_the_light_a_dose_is_the_time_a_frame_was_shown_at_the_plate_s_height():
    ledger = Ledger()
    ledger.add(0.0, "homed", 0)
    ledger.add(1.0, "z", 50)
    ledger.add(4.0, "z", 100)
    got = frame_doses([frame("a", 2.0, 3.5), frame("", 3.5, 4.5, kind="black"), frame("b", 4.5, 6.0)], ledger)
    assert [(d["sha256"], d["z_um"], d["moved"]) for d in got] == [("a", 50, False), ("b", 100, False)]
    assert [d["seconds"] for d in got] == pytest.approx([1.5, 1.5])
