"""The package's quaternion arithmetic (x, y, z, w): known quarter turns, and property tests
(hypothesis) that every matrix is a rotation, that it is Rodrigues' for the quaternion's axis
and angle, and that the product composes as the matrices do."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from posefield.quaternions import matrix_from_quat_xyzw, quat_multiply

#: Unit quaternions (x, y, z, w): four components kept away from a zero norm, then normalised.
COMPONENTS = arrays(np.float64, 4, elements=st.floats(-1.0, 1.0, allow_nan=False, allow_infinity=False))
QUATERNIONS = COMPONENTS.filter(lambda q: np.linalg.norm(q) > 0.1).map(lambda q: q / np.linalg.norm(q))


def about(axis: str, degrees: float) -> np.ndarray:
    """The quaternion (x, y, z, w) turning `degrees` about a world axis."""
    half = np.radians(degrees) / 2
    return np.array([*(np.sin(half) * np.eye(3)["xyz".index(axis)]), np.cos(half)])


@pytest.mark.parametrize(
    "axis, expected",
    [
        # A quarter turn (right-handed) about each axis, as the columns: where x, y and z go.
        ("x", [[1, 0, 0], [0, 0, -1], [0, 1, 0]]),
        ("y", [[0, 0, 1], [0, 1, 0], [-1, 0, 0]]),
        ("z", [[0, -1, 0], [1, 0, 0], [0, 0, 1]]),
    ],
)
def test_a_quarter_turn_about_each_axis(axis, expected):
    assert np.allclose(matrix_from_quat_xyzw(about(axis, 90.0)), expected, atol=1e-15)


def test_the_identity_and_the_half_turns():
    assert np.array_equal(matrix_from_quat_xyzw([0.0, 0.0, 0.0, 1.0]), np.eye(3))
    for axis in "xyz":
        diagonal = np.where(np.arange(3) == "xyz".index(axis), 1.0, -1.0)
        assert np.allclose(matrix_from_quat_xyzw(about(axis, 180.0)), np.diag(diagonal), atol=1e-15)


def test_it_is_vectorised_over_leading_axes():
    rng = np.random.default_rng(7)
    q = rng.normal(size=(5, 3, 4))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    matrices = matrix_from_quat_xyzw(q)
    assert matrices.shape == (5, 3, 3, 3)
    assert np.array_equal(matrices[2, 1], matrix_from_quat_xyzw(q[2, 1]))
    assert matrix_from_quat_xyzw([[0.0, 0.0, 0.0, 1.0]]).shape == (1, 3, 3)  # lists too


@settings(max_examples=200, deadline=None)
@given(QUATERNIONS)
def test_every_matrix_is_a_rotation(q):
    m = matrix_from_quat_xyzw(q)
    assert np.allclose(m @ m.T, np.eye(3), atol=1e-12)
    assert np.isclose(np.linalg.det(m), 1.0, atol=1e-12)
    assert np.allclose(matrix_from_quat_xyzw(-q), m, atol=1e-15)  # q and -q: the same rotation


@settings(max_examples=200, deadline=None)
@given(QUATERNIONS)
def test_it_is_rodrigues_for_the_axis_and_angle(q):
    sine = np.linalg.norm(q[:3])  # of half the angle
    angle = 2 * np.arctan2(sine, q[3])
    axis = q[:3] / sine if sine > 1e-13 else np.array([1.0, 0.0, 0.0])  # (a turn of ~0 or ~360°: any axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    rodrigues = np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k
    assert np.allclose(matrix_from_quat_xyzw(q), rodrigues, atol=1e-12)


@settings(max_examples=200, deadline=None)
@given(QUATERNIONS, QUATERNIONS)
def test_the_product_composes_as_the_matrices_do(a, b):
    ab = quat_multiply(a, b)
    assert np.isclose(np.linalg.norm(ab), 1.0, atol=1e-12)
    assert np.allclose(matrix_from_quat_xyzw(ab), matrix_from_quat_xyzw(a) @ matrix_from_quat_xyzw(b), atol=1e-12)


def test_the_product_broadcasts_and_has_the_identity():
    identity = np.array([0.0, 0.0, 0.0, 1.0])
    q = np.array([[0.5, 0.5, 0.5, 0.5], about("y", 30.0)])
    assert np.allclose(quat_multiply(q, identity), q) and np.allclose(quat_multiply(identity, q), q)
    # Two quarter turns about z are a half turn about z.
    assert np.allclose(quat_multiply(about("z", 90.0), about("z", 90.0)), about("z", 180.0))
