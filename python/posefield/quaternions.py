"""Quaternion arithmetic on numpy arrays, in posefield's layout: (..., 4) as x, y, z, w.

The one place the package turns a quaternion into a matrix or multiplies two; everything
broadcasts over leading axes (a joint, a frame, a frame's joints), so no Python loop is needed.
Values from elsewhere in another layout (viser's and Blender's w, x, y, z) are reordered where
they arrive, before they reach these functions.

>>> import numpy as np
>>> quarter_turn_about_z = np.array([0.0, 0.0, np.sqrt(0.5), np.sqrt(0.5)])
>>> (matrix_from_quat_xyzw(quarter_turn_about_z) @ [1.0, 0.0, 0.0]).round(12) + 0.0
array([0., 1., 0.])
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt


def matrix_from_quat_xyzw(quat_xyzw: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """The 3x3 rotation matrix of each unit quaternion (x, y, z, w): shape (..., 3, 3) for
    (..., 4). A matrix turns column vectors: `matrix @ v` is `v` rotated by the quaternion."""
    x, y, z, w = np.moveaxis(np.asarray(quat_xyzw, dtype=float), -1, 0)
    rows = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]
    return np.stack([np.stack(row, axis=-1) for row in rows], axis=-2)


def quat_multiply(a: npt.ArrayLike, b: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """The Hamilton product `a b` of quaternions (x, y, z, w), broadcasting: the rotation `b`
    followed by `a` (`matrix_from_quat_xyzw(a b) = matrix_from_quat_xyzw(a) @ matrix_from_quat_xyzw(b)`)."""
    ax, ay, az, aw = np.moveaxis(np.asarray(a, dtype=float), -1, 0)
    bx, by, bz, bw = np.moveaxis(np.asarray(b, dtype=float), -1, 0)
    return np.stack(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ],
        axis=-1,
    )
