"""The viewer's background loops: a tick called a fixed number of times a second, drift-free,
that survives anything one tick does. A session's solver steps, a replay's clock and the crowd
all run on one.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable

log = logging.getLogger("posefield.viewer")

#: The loop catches up on ticks it is late for, up to this much lateness.
MAX_LAG_S = 0.1


def run_paced(rate_hz: float, stop: threading.Event, tick: Callable[[], None], failed: Callable[[], None]) -> None:
    """Calls `tick` `rate_hz` times a second, drift-free, until `stop` is set. An exception in
    `tick` goes to `failed` (called inside the `except`, for logging) and the loop goes on."""
    period = 1.0 / rate_hz
    next_tick = time.perf_counter()
    while not stop.is_set():
        try:
            tick()
        except Exception:  # the loop must survive anything one step does
            failed()
        next_tick += period
        delay = next_tick - time.perf_counter()
        if delay > 0:
            stop.wait(delay)
        elif delay < -MAX_LAG_S:
            next_tick = time.perf_counter()  # fell far behind (a stall): do not try to catch up


class PacedLoop:
    """A background thread calling `_tick` `_hz()` times a second ([`run_paced`]) until stopped.
    A tick that raises is counted in `errors` and logged with its traceback (the first five, then
    every thousandth, saying what failed: `_doing()`), and the loop goes on. A session's solver,
    a replay's clock and the crowd are paced loops."""

    name: str

    def __init__(self) -> None:
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        #: Ticks that raised so far.
        self.errors = 0

    def start(self) -> None:
        """Starts the background loop (idempotent)."""
        if self._thread is None:
            self._thread = threading.Thread(target=self._loop, name=f"posefield-{self.name}", daemon=True)
            self._thread.start()

    def stop(self, timeout: float = 2.0) -> None:
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout)

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def _hz(self) -> float:
        raise NotImplementedError

    def _tick(self) -> None:
        raise NotImplementedError

    def _doing(self) -> str:
        """What a tick does, for the log line of one that failed ("step 12", "drawing a frame")."""
        return "a tick"

    def _failed(self) -> None:
        self.errors += 1
        if self.errors <= 5 or self.errors % 1000 == 0:
            log.exception("%s: %s failed (%d errors so far); continuing", self.name, self._doing(), self.errors)

    def _loop(self) -> None:
        run_paced(self._hz(), self._stop, self._tick, self._failed)
