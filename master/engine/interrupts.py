"""A second Ctrl-C (or SIGTERM) that ends a run at once, even inside a long FMU call.

Python runs signal handlers in the main thread between bytecodes, so while the main
thread is inside an FMU's C function (an fmi2DoStep that computes for minutes) neither the
first signal nor the second is seen until the call returns. The first signal is meant to
wait for the step (the run stops cleanly after it, see ``execution._catch_signals``); the
second is meant to end the run now. :class:`AbortWatch` makes that possible:

* ``signal.set_wakeup_fd`` has the interpreter's C-level handler write the number of
  every signal into a pipe the moment it arrives; a watcher thread reads it (ctypes
  releases the GIL during FMU calls, so the thread runs while the main thread waits);
* on the first, the watcher calls ``on_first()`` (the run control's flag, which the
  compiled core looks at after every step: it returns, and the main thread's handler then
  stops the run after that step);
* on the second stop signal the watcher gives the main thread ``GRACE`` seconds to take
  it itself (it does at once when it is running Python code: the run then ends through
  its ordinary path, which marks the watch ``closing``);
* if it does not, the main thread is stuck in a C call: the watcher calls the run's
  ``on_abort(signum)``, which (in :mod:`master.engine.execution`) writes out what the
  observers hold (:meth:`Observer.abort`: the recorded rows, the report with status
  ``interrupted``) and ends the process with ``128 + signal`` (130 for Ctrl-C, 143 for
  SIGTERM), its output locks removed. The units get no fmi2Terminate or
  fmi2FreeInstance: one of them is inside a call, and FMI forbids a second call into it;
  the operating system frees them, and the next run removes the unpack folder.

Active only for a run in the main thread (where its signal handlers are installed).
"""
from __future__ import annotations

import os
import signal
import threading
from contextlib import contextmanager
from typing import Callable, Optional

#: seconds the main thread has to take the second signal itself before the watcher ends
#: the process
GRACE = 0.5
_STOP_NUMBERS = {int(signal.SIGINT), int(signal.SIGTERM)}


class AbortWatch:
    """Watches the stop signals of one run; ``on_abort(signum)`` ends it from the watcher
    thread (it does not return: the process ends)."""

    def __init__(self, on_abort: Callable[[int], None], grace: float = GRACE,
                 on_first: Optional[Callable[[], None]] = None):
        self.on_abort, self.grace, self.on_first = on_abort, grace, on_first
        self._handled = threading.Event()   # the main thread is ending the run itself
        self._lock = threading.Lock()       # held while the run's observers finish
        self._thread = None
        if threading.current_thread() is not threading.main_thread():
            return
        self._r, self._w = os.pipe()
        os.set_blocking(self._w, False)
        try:
            self._previous = signal.set_wakeup_fd(self._w, warn_on_full_buffer=False)
        except ValueError:  # not the main thread of the main interpreter
            os.close(self._r)
            os.close(self._w)
            return
        self._thread = threading.Thread(target=self._watch, name="master-abort-watch", daemon=True)
        self._thread.start()

    def _watch(self) -> None:
        seen = 0
        while True:
            data = os.read(self._r, 64)
            if not data or self._handled.is_set():
                return
            now = seen + sum(1 for b in data if b in _STOP_NUMBERS)
            if seen == 0 < now and self.on_first is not None:
                self.on_first()
            seen = now
            if seen < 2:
                continue
            if self._handled.wait(self.grace):
                return
            with self._lock:
                if not self._handled.is_set():
                    self.on_abort(data[-1] if data[-1] in _STOP_NUMBERS else int(signal.SIGINT))

    @contextmanager
    def closing(self):
        """Around the run's own ending: the watcher leaves it alone (or, if it is writing
        out already, the process ends before the main thread goes on)."""
        self._handled.set()
        try:
            with self._lock:
                yield
        finally:
            self._stop()

    def _stop(self) -> None:
        if self._thread is None:
            return
        signal.set_wakeup_fd(self._previous)
        os.write(self._w, b"\0")  # wakes the watcher, which sees the run handled
        self._thread.join()
        os.close(self._r)
        os.close(self._w)
        self._thread = None
