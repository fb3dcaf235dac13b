//! Thin PyO3 bindings of posefield-core: extract arguments, release the GIL, call the core,
//! convert the result. No logic lives here.

mod convert;
mod database;
mod distributed;
mod errors;
mod memory;
mod motion;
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
    m.add_function(wrap_pyfunction!(database::survey_rigs, m)?)?;
    m.add_function(wrap_pyfunction!(database::hash_file, m)?)?;
    m.add_function(wrap_pyfunction!(distributed::skeleton_to_json, m)?)?;
    m.add_function(wrap_pyfunction!(distributed::map_clips, m)?)?;
    m.add_function(wrap_pyfunction!(distributed::merge_cells, m)?)?;
    m.add_function(wrap_pyfunction!(distributed::reduce_cell, m)?)?;
    m.add_function(wrap_pyfunction!(distributed::assemble, m)?)?;
    m.add_function(wrap_pyfunction!(distributed::chosen_frames, m)?)?;
    m.add_function(wrap_pyfunction!(distributed::complete_clips, m)?)?;
    m.add_class::<solver::PySolver>()?;
    m.add_function(wrap_pyfunction!(solver::track_clip, m)?)?;
    m.add_function(wrap_pyfunction!(solver::track_path, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
