"""Live mode: while on, every change Blender evaluates (moving a target in the viewport, a
script setting its location) steps the solver once if a target moved, and the pose goes onto
the armature's pose bones.

A depsgraph handler rather than a modal timer: it runs exactly when something changed, as often
as the viewport updates while dragging, and costs nothing while nothing moves. Its own writes to
the armature come back as one more update, which it recognises by the targets not having moved.
Each update's cost (seconds, only the updates that stepped) is kept in `timings` (the last 1000).
"""

from __future__ import annotations

import time
from collections import deque
from typing import TYPE_CHECKING

import bpy
import numpy as np

if TYPE_CHECKING:  # not imported at run time: the panel asks `running()` before numpy is known to import
    from .session import Session

#: The running session (None when live mode is off), the inputs it last stepped to, why it stopped.
state: dict = {"session": None, "last": None, "status": ""}
timings: deque[float] = deque(maxlen=1000)


def running() -> bool:
    return state["session"] is not None


def start(session: Session) -> None:
    stop()
    session.rig.use_quaternions(bpy.data.objects[session.armature])
    state.update(session=session, last=None, status="")
    timings.clear()
    bpy.app.handlers.depsgraph_update_post.append(on_update)
    bpy.app.handlers.load_pre.append(on_load)


def stop(status: str = "") -> None:
    app = bpy.app.handlers
    for handlers, handler in ((app.depsgraph_update_post, on_update), (app.load_pre, on_load)):
        while handler in handlers:
            handlers.remove(handler)
    state.update(session=None, last=None, status=status)


def on_load(*_args) -> None:
    """Another file: its objects are not the session's."""
    stop()


def on_update(scene, depsgraph) -> None:
    session: Session | None = state["session"]
    if session is None:
        return
    began = time.perf_counter()
    try:
        inputs = session.inputs()
        if state["last"] is not None and np.array_equal(inputs, state["last"]):
            return
        obj = bpy.data.objects[session.armature]
        session.rig.write_pose(obj, *session.step(inputs))
    except Exception as e:  # a handler has nobody to report to: stop, and say why in the panel
        stop(f"live mode stopped: {e}".splitlines()[0])
        return
    state["last"] = inputs
    timings.append(time.perf_counter() - began)
