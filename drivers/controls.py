"""The operator's pause, resume and abort requests, from another thread (the keyboard) or a signal handler."""

from __future__ import annotations

import threading


class Controls:
    """Pause, resume and abort requests: pause takes effect between layers, abort at once."""

    def __init__(self):
        self._pause = threading.Event()
        self._abort = threading.Event()
        self.abort_reason = ""

    def pause(self):
        self._pause.set()

    def resume(self):
        self._pause.clear()

    def toggle_pause(self):
        (self.resume if self.paused else self.pause)()

    def abort(self, reason="abort requested"):
        self.abort_reason = reason
        self._abort.set()

    @property
    def paused(self):
        return self._pause.is_set()

    @property
    def aborted(self):
        return self._abort.is_set()
