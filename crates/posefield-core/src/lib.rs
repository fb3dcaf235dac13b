//! posefield-core: potential-field guided inverse kinematics for human characters.
//!
//! The pure-Rust core of posefield (no Python here). It reads motion capture, knows where every
//! joint is, builds a pose database offline and solves reaching at runtime.
//!
//! # Conventions
//! - **Spaces.** `local` is a joint's parent space; `model` is the character's space: origin at
//!   the character root (the hips joint, see [`Roles::root`]), axes the character frame derived
//!   from the rig's rest pose (`x` the character's left, `y` up, `z` forward: glTF's convention,
//!   right-handed, so its right is `-x`), whatever the rig's joint axes; `world` is the file's
//!   global space. Transforms name both ends: `world_from_joint = world_from_parent *
//!   parent_from_joint`. The root joint's own axes are internal to the solver.
//! - **Handedness and up.** Right-handed, as BVH. Rigs are Y-up or Z-up ([`UpAxis`]); nothing
//!   in the core assumes one of them except where it asks [`Skeleton::up`].
//! - **Units.** Lengths are kept in the rig's own units (so a file written back is the file read);
//!   [`Skeleton::cm_per_unit`] converts. Everything reported to people is in centimetres and
//!   degrees, with `_cm` / `_deg` in the name.
//! - **Rotations.** Unit quaternions (`glam::DQuat`, stored `x, y, z, w`). Euler angles exist only
//!   at the BVH boundary.
//! - **Layouts.** Flat arrays indexed by joint; parents come before children.
//!
//! # Example
//! ```
//! use posefield_core::{io::bvh, Space};
//! let text = b"HIERARCHY\nROOT Hips\n{\n OFFSET 0 90 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n JOINT Head\n {\n  OFFSET 0 70 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 10 0\n  }\n }\n}\nMOTION\nFrames: 1\nFrame Time: 0.0333333\n0 90 0 0 0 90 0 0 0\n";
//! let motion = bvh::parse(text, "tiny.bvh", &Default::default()).unwrap();
//! let positions = motion.positions(Space::World);
//! assert!((positions[1].y - 160.0).abs() < 1e-9);
//! ```

pub mod archive;
pub mod character;
pub mod database;
pub mod error;
pub mod eval;
mod field;
pub mod format;
mod grid;
mod hierarchy;
pub mod io;
mod kdtree;
pub mod limits;
pub mod math;
pub mod motion;
pub mod offline;
pub mod packing;
pub mod pose;
mod rig;
pub mod roles;
pub mod settings;
pub mod skeleton;
pub mod solver;
pub mod tracking;

pub use database::{Candidate, PoseDatabase};
pub use error::{Error, Result};
pub use hierarchy::{Channel, Hierarchy};
pub use motion::Motion;
pub use pose::{Pose, Space, Transform};
pub use rig::{RigOverrides, Units, UpAxis};
pub use roles::{Limb, LimbPart, Role, Roles, Side};
pub use skeleton::Skeleton;
pub use solver::{FieldData, Weighted};
