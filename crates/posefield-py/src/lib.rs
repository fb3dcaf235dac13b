//! Thin PyO3 bindings of posefield-core: extract arguments, release the GIL, call the core,
//! convert the result. No logic lives here.

mod batch;
mod character;
mod convert;
mod database;
mod distributed;
mod errors;
mod eval;
mod memory;
mod motion;
mod settings;
mod solver;

use pyo3::prelude::*;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    errors::register(m)?;
    m.add_class::<motion::PySkeleton>()?;
    m.add_class::<motion::PyPose>()?;
    m.add_class::<motion::PyMotion>()?;
    m.add_function(wrap_pyfunction!(motion::load_motion, m)?)?;
    m.add_function(wrap_pyfunction!(motion::load_motions, m)?)?;
    m.add_function(wrap_pyfunction!(motion::load_clips, m)?)?;
    m.add_function(wrap_pyfunction!(motion::parse_bvh, m)?)?;
    m.add_class::<database::PyPoseDatabase>()?;
    m.add_class::<database::PyBuilder>()?;
    m.add_function(wrap_pyfunction!(database::find_clips, m)?)?;
    m.add_function(wrap_pyfunction!(database::read_library_clips, m)?)?;
    m.add_function(wrap_pyfunction!(database::survey_rigs, m)?)?;
    m.add_function(wrap_pyfunction!(database::hash_file, m)?)?;
    m.add_function(wrap_pyfunction!(distributed::skeleton_to_json, m)?)?;
    m.add_function(wrap_pyfunction!(distributed::map_clips, m)?)?;
    m.add_function(wrap_pyfunction!(distributed::merge_cells, m)?)?;
    m.add_function(wrap_pyfunction!(distributed::reduce_cell, m)?)?;
    m.add_function(wrap_pyfunction!(distributed::assemble, m)?)?;
    m.add_function(wrap_pyfunction!(distributed::chosen_frames, m)?)?;
    m.add_function(wrap_pyfunction!(distributed::complete_clips, m)?)?;
    m.add_function(wrap_pyfunction!(character::retarget, m)?)?;
    m.add_class::<solver::PySolver>()?;
    m.add_class::<solver::StepReport>()?;
    m.add_class::<eval::PyPoseReference>()?;
    m.add_function(wrap_pyfunction!(eval::track_clip, m)?)?;
    m.add_function(wrap_pyfunction!(eval::track_path, m)?)?;
    m.add_class::<batch::PySolverBatch>()?;
    m.add_function(wrap_pyfunction!(settings::build_settings_info, m)?)?;
    m.add_function(wrap_pyfunction!(settings::solver_settings_info, m)?)?;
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
    m.add("FORMAT_VERSION", posefield_core::offline::FORMAT_VERSION)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
