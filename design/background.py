"""Run one function in a forked child process while the caller goes on: the second core's share of the solver.

design.optimize makes the one-step design M^(1) exact while the inner loop still runs: the two need nothing from
each other, and on the 2-core machines here that takes the M^(1) exactification off the critical path. The child is
forked (it inherits the arrays and the closest-point tree, nothing is pickled on the way in) and sends its result
back through a pipe. Where fork is unavailable (Windows, or ``FAB_SERIAL=1`` in the environment), or the child dies,
the function simply runs in the caller when its result is asked for.
"""

from __future__ import annotations

import multiprocessing
import os
import sys
import time
import traceback

from design.throttle import REPORT_EVERY_S


def can_fork() -> bool:
    """Whether work may go to forked processes here: fork exists (not Windows) and ``FAB_SERIAL`` is not set."""
    return not os.environ.get("FAB_SERIAL") and sys.platform != "win32" \
        and "fork" in multiprocessing.get_all_start_methods()


def _child(conn, fn, args, kwargs):  # pragma: no cover - runs in the forked child (coverage does not follow)
    try:
        conn.send(("ok", fn(*args, **kwargs)))
    except BaseException as exc:  # noqa: BLE001 - handed to the parent, which re-raises it
        try:
            conn.send(("error", exc))
        except Exception:  # an unpicklable exception: send its text
            conn.send(("error", RuntimeError("".join(traceback.format_exception(exc)))))
    finally:
        conn.close()
        os._exit(0)  # no atexit handlers, no flushing of the parent's inherited buffers


class Background:
    """``Background(fn, *args, **kwargs).result()`` is ``fn(*args, **kwargs)``, computed in a forked child.

    ``result()`` may be asked for more than once: the value is kept. ``in_caller``: more keyword arguments for
    ``fn`` when it runs in the caller instead (serial, or the child lost), such as a progress callback, which a
    child must not have (its lines would interleave with the caller's)."""

    def __init__(self, fn, *args, in_caller: dict | None = None, **kwargs):
        self.fn, self.args, self.kwargs = fn, args, kwargs
        self.in_caller = in_caller or {}
        self._proc = self._conn = None
        self._done = False
        self._value = None
        self.forked = False
        if not can_fork():
            return
        ctx = multiprocessing.get_context("fork")
        self._conn, child_conn = ctx.Pipe(duplex=False)
        sys.stderr.flush()
        sys.stdout.flush()
        self._proc = ctx.Process(target=_child, args=(child_conn, fn, args, kwargs), daemon=True)
        self._proc.start()
        child_conn.close()
        self.forked = True

    def result(self, on_wait=None, every_s: float = REPORT_EVERY_S):
        """The value; while waiting for the child, ``on_wait(seconds waited)`` is called every ``every_s``."""
        if not self._done:
            try:
                self._value = ("ok", self._compute(on_wait, every_s))
            except Exception as exc:  # kept too: asking again raises it again, it does not run fn a second time
                self._value = ("error", exc)
            self._done = True
        status, value = self._value
        if status == "error":
            raise value
        return value

    def _here(self):
        return self.fn(*self.args, **self.kwargs, **self.in_caller)

    def _compute(self, on_wait, every_s):
        if self._proc is None:
            return self._here()
        try:
            t0 = time.perf_counter()
            while on_wait is not None and not self._conn.poll(every_s):
                on_wait(time.perf_counter() - t0)
            status, value = self._conn.recv()
        except (EOFError, OSError):  # the child died (killed, out of memory): do the work here
            status, value = "lost", None
        finally:
            self._conn.close()
            self._proc.join()
            self._proc = None
        if status == "ok":
            return value
        if status == "error":
            raise value
        return self._here()

    def cancel(self) -> None:
        """Stop the child if it still runs (the caller failed or was interrupted)."""
        if self._proc is not None:
            self._proc.terminate()
            self._proc.join()
            self._conn.close()
            self._proc = None
