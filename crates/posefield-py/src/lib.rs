//! Thin PyO3 bindings of posefield-core: extract arguments, release the GIL, call the core,
//! convert the result. No logic lives here.

mod batch;
mod character;
mod convert;
mod database;
mod distributed;
mod errors;
mod eval;
mod matching;
mod memory;
mod motion;
mod rig;
mod settings;
mod solver;

use pyo3::prelude::*;

/// The extension module: every class and function the bindings define, and the names the core
/// defines once (methods, spaces, roles) for Python's choices and messages.
#[pymodule]
mod _core {
    use pyo3::prelude::*;

    #[pymodule_export]
    use crate::motion::{
        load_clips, load_motion, load_motions, parse_bvh, PyMotion, PyPose, PySkeleton,
    };

    #[pymodule_export]
    use crate::database::{
        find_clips, hash_file, read_library_clips, survey_rigs, PyBuilder, PyPoseDatabase,
    };

    #[pymodule_export]
    use crate::distributed::{
        assemble, chosen_frames, complete_clips, map_clips, merge_cells, reduce_cell,
        skeleton_to_json,
    };

    #[pymodule_export]
    use crate::character::retarget;

    #[pymodule_export]
    use crate::solver::{PySolver, StepReport};

    #[pymodule_export]
    use crate::eval::{track_clip, track_path, PyPoseReference};

    #[pymodule_export]
    use crate::matching::PyMatchView;

    #[pymodule_export]
    use crate::batch::PySolverBatch;

    #[pymodule_export]
    use crate::rig::PyRig;

    #[pymodule_export]
    use crate::settings::{build_settings_info, solver_settings_info};

    #[pymodule_init]
    fn init(m: &Bound<'_, PyModule>) -> PyResult<()> {
        crate::errors::register(m)?;
        // The names the core defines, once: Python's choices and messages are derived from them.
        m.add(
            "METHODS",
            posefield_core::solver::Method::ALL
                .map(|m| m.name())
                .to_vec(),
        )?;
        m.add(
            "SPACES",
            posefield_core::Space::ALL.map(|s| s.name()).to_vec(),
        )?;
        let roles: Vec<String> = posefield_core::Role::all()
            .into_iter()
            .map(|r| r.name())
            .collect();
        m.add("ROLES", roles)?;
        m.add("LIMIT_VIOLATION_DEG", posefield_core::limits::VIOLATION_DEG)?;
        m.add("ACCEL_SKIP_FRAMES", posefield_core::eval::ACCEL_SKIP_FRAMES)?;
        m.add("FORMAT_VERSION", posefield_core::offline::FORMAT_VERSION)?;
        m.add("__version__", env!("CARGO_PKG_VERSION"))?;
        Ok(())
    }
}
