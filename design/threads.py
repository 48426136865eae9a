"""One BLAS thread for the solver's work: its parallelism is design.background's forked child, not BLAS's.

numpy's OpenBLAS starts a worker thread per core and keeps it spinning between calls. The solver makes many
short BLAS calls on small dense blocks, where the worker brings nothing, and while M^(1) is made exact in a
forked child both processes' workers competed for the two cores with both main threads. On
sub_mountain_loop1 at 35k faces (`fab design`, 2 cores) the inner loop took 34.9 s beside the child, 16.2 s
alone; with one BLAS thread it takes 14.0 s beside it, and the whole run 40 s instead of 68 s.
"""

from __future__ import annotations

from threadpoolctl import threadpool_limits


def one_blas_thread():
    """A context manager: BLAS (OpenBLAS, MKL, BLIS) runs on the calling thread only, until it exits."""
    return threadpool_limits(limits=1, user_api="blas")
