"""A viewer's inputs: every value that comes from a browser, validated before it is used, and the
guard that keeps a GUI callback from ever raising.

Wrong types and non-finite numbers raise `InvalidMessage` (and change nothing); finite numbers out
of range are clamped. A `guarded_callback` logs a rejected value, puts the controls back and
counts it. Nothing here knows viser or the solver.
"""

from __future__ import annotations

import functools
import logging
import math
import numbers
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

log = logging.getLogger("posefield.viewer")


class InvalidMessage(ValueError):
    """A value from a browser that was rejected (wrong type, not finite, unknown choice)."""


def _is_number(v: Any) -> bool:
    return isinstance(v, numbers.Real) and not isinstance(v, bool)


def as_number(value: Any, lo: float, hi: float) -> float:
    """A finite real number clamped to [lo, hi]; anything else raises InvalidMessage."""
    if not _is_number(value):
        raise InvalidMessage(f"expected a number, got {type(value).__name__} {value!r:.40}")
    v = float(value)
    if not math.isfinite(v):
        raise InvalidMessage(f"expected a finite number, got {v}")
    return min(max(v, lo), hi)


def _numbers(value: Any, n: int, what: str) -> np.ndarray:
    """`n` finite real numbers (any sequence or array); anything else raises InvalidMessage."""
    if isinstance(value, str | bytes) or not isinstance(value, Sequence | np.ndarray):
        raise InvalidMessage(f"expected {what}, got {type(value).__name__} {value!r:.40}")
    items = list(value.tolist() if isinstance(value, np.ndarray) else value)
    if len(items) != n or not all(_is_number(v) for v in items):
        raise InvalidMessage(f"expected {what}, got {value!r:.60}")
    v = np.array(items, dtype=float)
    if not np.all(np.isfinite(v)):
        raise InvalidMessage(f"expected finite numbers, got {v.tolist()}")
    return v


def as_vector3(value: Any) -> np.ndarray:
    """Three finite real numbers (any sequence or array); anything else raises InvalidMessage."""
    return _numbers(value, 3, "three numbers")


def as_quaternion_wxyz(value: Any) -> np.ndarray:
    """A rotation from four finite numbers (w, x, y, z: viser's order), normalised, as
    (x, y, z, w) (posefield's); a zero or non-finite one raises InvalidMessage."""
    q = _numbers(value, 4, "four numbers (w, x, y, z)")
    norm = float(np.linalg.norm(q))
    if not norm > 1e-6:
        raise InvalidMessage(f"expected a finite non-zero quaternion, got {q.tolist()}")
    w, x, y, z = q / norm
    return np.array([x, y, z, w])


def as_position(value: Any, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, bool]:
    """A point clamped to the box [lo, hi], and whether it had to be clamped."""
    v = as_vector3(value)
    clamped = np.clip(v, lo, hi)
    return clamped, bool(np.any(clamped != v))


def as_choice(value: Any, choices: Sequence[str]) -> str:
    """One of `choices`; anything else raises InvalidMessage listing them."""
    if not isinstance(value, str) or value not in choices:
        raise InvalidMessage(f"{value!r:.40} is not a choice; choices are: {', '.join(choices)}")
    return value


def guarded_callback(
    fn: Callable[[Any], Any],
    client_id: int,
    lock: Any,
    syncing: Callable[[], bool],
    restore: Callable[[], None],
    rejected: Callable[[], None],
) -> Callable[[Any], None]:
    """A GUI callback that never raises: ignored while the controls are being synced, run under
    `lock`; a rejected value (InvalidMessage) is logged, the controls `restore`d and `rejected`
    counted, and anything else is logged and the controls restored (a callback must never take
    the server down)."""

    @functools.wraps(fn)
    def callback(event: Any) -> None:
        if syncing():
            return
        with lock:
            try:
                fn(event)
            except InvalidMessage as e:
                log.warning("client %s: rejected a value: %s", client_id, e)
                restore()
                rejected()  # counted once the controls are back
            except Exception:
                log.exception("client %s: callback %s failed", client_id, fn)
                restore()

    return callback
