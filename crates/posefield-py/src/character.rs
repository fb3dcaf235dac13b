//! The `character=` argument: a skeleton, a motion or a file, as a core `Character`.

use std::path::PathBuf;
use std::sync::Arc;

use posefield_core::character::Character;
use posefield_core::io;
use posefield_core::PoseDatabase;
use pyo3::prelude::*;

use crate::errors::{IntoPy, InvalidInputError};
use crate::motion::{PyMotion, PySkeleton};

/// The character to animate: the database's own (None), a `Skeleton`, a `Motion` (its first
/// frame gives the joints no database moves their pose) or a path to a motion file (BVH or glTF).
pub fn character_from(
    py: Python<'_>,
    db: &PoseDatabase,
    character: Option<&Bound<'_, PyAny>>,
) -> PyResult<Arc<Character>> {
    match character.filter(|c| !c.is_none()) {
        None => Ok(Arc::new(db.character().clone())),
        Some(value) => given_character(py, value),
    }
}

/// A character from a `Skeleton`, a `Motion` or a path to a motion file (BVH or glTF).
pub fn given_character(py: Python<'_>, value: &Bound<'_, PyAny>) -> PyResult<Arc<Character>> {
    if let Ok(skeleton) = value.cast::<PySkeleton>() {
        let skeleton = skeleton.borrow().inner.clone();
        return Ok(Arc::new(Character::new(skeleton).py_err()?));
    }
    let motion = if let Ok(motion) = value.cast::<PyMotion>() {
        motion.borrow().inner.clone()
    } else if let Ok(path) = value.extract::<PathBuf>() {
        py.detach(|| io::read_motion(&path, &Default::default()))
            .py_err()?
    } else {
        return Err(InvalidInputError::new_err(format!(
            "character must be a Skeleton, a Motion or a path to a motion file (BVH or glTF), got {}",
            value.get_type().name()?
        )));
    };
    let character = Character::new(motion.skeleton().clone()).py_err()?;
    if motion.num_frames() == 0 {
        return Ok(Arc::new(character));
    }
    Ok(Arc::new(
        character.with_base_pose(&motion.pose(0)).py_err()?,
    ))
}

/// `motion` retargeted onto `character` (a `Skeleton`, a `Motion` or a path to a motion file (BVH or glTF)): every
/// frame's body pose carried over (each bone pointing the same way), the root moved with lengths
/// scaled by the ratio of body sizes; helper bones take a share of their limb's twist, fingers
/// and the like keep the character's own pose.
#[pyfunction]
pub fn retarget(
    py: Python<'_>,
    motion: &PyMotion,
    character: &Bound<'_, PyAny>,
) -> PyResult<PyMotion> {
    let target = given_character(py, character)?;
    let m = &motion.inner;
    let inner = py
        .detach(|| {
            let source = Character::new(m.skeleton().clone())?;
            target.retarget(&source, m)
        })
        .py_err()?;
    Ok(PyMotion { inner })
}
