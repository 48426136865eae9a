"""design.threads: BLAS runs on one thread inside the solver, and as before outside it."""

from threadpoolctl import threadpool_info

from design.threads import one_blas_thread


def _blas_threads():
    return [lib["num_threads"] for lib in threadpool_info() if lib["user_api"] == "blas"]


def test_one_blas_thread_inside_and_the_old_count_after():
    import numpy  # noqa: F401 - loads numpy's BLAS, which threadpoolctl then finds

    before = _blas_threads()
    assert before, "numpy's BLAS was not found"
    with one_blas_thread():
        assert set(_blas_threads()) == {1}
    assert _blas_threads() == before
