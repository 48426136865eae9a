"""design.background: the forked child's result, its errors, and the serial fallback are all the caller's."""

import os
import time

import numpy as np
import pytest

from design.background import Background
from design.errors import DesignError


def _work(a, scale=1.0):
    return {"pid": os.getpid(), "x": np.asarray(a) * scale}


def _fail(msg):
    raise DesignError(msg)


def test_result_comes_from_a_child_process():
    job = Background(_work, np.arange(5), scale=2.0)
    out = job.result()
    assert job.forked and out["pid"] != os.getpid()
    assert np.array_equal(out["x"], np.arange(5) * 2.0)


def test_an_error_in_the_child_is_raised_in_the_caller():
    with pytest.raises(DesignError, match="no such shape"):
        Background(_fail, "no such shape").result()


def test_serial_when_asked(monkeypatch):
    monkeypatch.setenv("FAB_SERIAL", "1")
    job = Background(_work, [1, 2])
    assert not job.forked and job.result()["pid"] == os.getpid()


def _slow_in_a_child(parent_pid):
    if os.getpid() != parent_pid:
        time.sleep(60)  # killed long before this ends
    return os.getpid()


def test_a_child_that_dies_is_redone_here():
    job = Background(_slow_in_a_child, os.getpid())
    job._proc.kill()  # as the kernel would on out-of-memory
    job._proc.join()
    assert job.result() == os.getpid()


def test_design_reports_where_m1_was_made_exact(monkeypatch):
    from design.optimize import design_surface
    from tests.conftest import grid_mesh
    from design.mesh import Mesh

    V, F = grid_mesh(6, 6)
    V = V.astype(float)
    V[:, 2] = 0.1 * (V[:, 0] - V[:, 0].mean()) ** 2
    a = design_surface(Mesh(V, F))
    monkeypatch.setenv("FAB_SERIAL", "1")
    b = design_surface(Mesh(V, F))
    assert a.iterations["exact_M1_in_background"] and not b.iterations["exact_M1_in_background"]
    # the same computation either way
    assert np.allclose(a.P, b.P) and np.allclose(a.X, b.X)
    assert a.metrics["M1"]["hausdorff_mean"] == pytest.approx(b.metrics["M1"]["hausdorff_mean"], rel=1e-9)


def test_the_result_can_be_asked_for_again():
    job = Background(_work, np.arange(3))
    first = job.result()
    assert job.result() is first  # kept, not computed a second time
    failing = Background(_fail, "twice")
    for _ in range(2):
        with pytest.raises(DesignError, match="twice"):
            failing.result()


def test_a_flag_set_after_the_fork_reaches_the_child():
    """design.optimize tells M^(1)'s exactification in the child that the optimum is exact through a shared
    RawValue set after the fork: the child must see it."""
    import multiprocessing

    flag = multiprocessing.RawValue("b", 0)

    def wait_for_flag():
        t = time.monotonic()
        while not flag.value and time.monotonic() - t < 20:
            time.sleep(0.005)
        return bool(flag.value)

    job = Background(wait_for_flag)
    flag.value = 1
    assert job.result() is True


def test_waiting_for_the_child_is_reported_and_a_caller_run_gets_its_own_arguments(monkeypatch):
    """While the caller waits, ``on_wait`` is called (the progress line of a long wait); where the function runs
    in the caller instead, it gets ``in_caller`` too (a progress callback a child must not have)."""
    import multiprocessing

    flag = multiprocessing.RawValue("b", 0)

    def wait_for_flag(**extra):
        t = time.monotonic()
        while not flag.value and time.monotonic() - t < 20:
            time.sleep(0.005)
        return bool(flag.value), extra

    waits = []
    job = Background(wait_for_flag, in_caller=dict(progress="caller's"))

    def on_wait(seconds):  # the child cannot finish before the caller has reported waiting once
        waits.append(seconds)
        flag.value = 1

    assert job.result(on_wait=on_wait, every_s=0.01) == (True, {}) and waits and waits[0] >= 0
    monkeypatch.setenv("FAB_SERIAL", "1")
    serial = Background(wait_for_flag, in_caller=dict(progress="caller's"))
    assert serial.result(on_wait=on_wait) == (True, {"progress": "caller's"})
