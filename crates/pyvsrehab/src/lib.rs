//! pyvsrehab: the Python bindings of vsrehab (`import pyvsrehab`).
//!
//! Thin wrappers only: each class holds its core value (`PyRobot { inner:
//! robot_kin::Robot }`), conversions live in [`conv`], the exception tree in [`errors`], result
//! objects in [`result`]. Long calls (batches, solves, sweeps, control runs) release the GIL.
//! The public Python names are listed in `crates/pyvsrehab/README.md`.

mod atlas;
mod batch;
#[cfg(feature = "scipy-openblas")]
mod blas;
mod conv;
mod errors;
mod linarm;
mod result;
mod robot;
mod shaping;
mod vsm;

use pyo3::prelude::*;

/// The compiled part of pyvsrehab; import `pyvsrehab` instead.
#[pymodule]
fn _pyvsrehab(m: &Bound<'_, PyModule>) -> PyResult<()> {
    #[cfg(feature = "scipy-openblas")]
    blas::single_thread();
    errors::register(m)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("MAX_ELEMENTS", conv::MAX_ELEMENTS)?;
    m.add("MAX_ROWS", conv::MAX_ROWS)?;
    m.add_class::<robot::PyRobot>()?;
    m.add_function(wrap_pyfunction!(robot::joints_to_inputs, m)?)?;
    m.add_function(wrap_pyfunction!(robot::inputs_to_joints, m)?)?;
    m.add_function(wrap_pyfunction!(robot::line, m)?)?;
    m.add_function(wrap_pyfunction!(robot::helix, m)?)?;
    m.add_function(wrap_pyfunction!(robot::arm_with_lowest_elbow, m)?)?;
    m.add_class::<shaping::PyIsotropyResult>()?;
    m.add_class::<shaping::PyAlignmentResult>()?;
    m.add_class::<shaping::PyModeResult>()?;
    m.add_class::<shaping::PyPathShape>()?;
    m.add_function(wrap_pyfunction!(shaping::shape_isotropy, m)?)?;
    m.add_function(wrap_pyfunction!(shaping::shape_alignment, m)?)?;
    m.add_function(wrap_pyfunction!(shaping::shape_mode, m)?)?;
    m.add_function(wrap_pyfunction!(shaping::shape_path, m)?)?;
    m.add_function(wrap_pyfunction!(shaping::shape_isotropy_batch, m)?)?;
    m.add_function(wrap_pyfunction!(atlas::workspace_atlas, m)?)?;
    m.add_class::<vsm::PyBeltIdlerVsm>()?;
    m.add_class::<vsm::PyAntagonisticVsm>()?;
    m.add_class::<vsm::PyVsmState>()?;
    m.add_class::<vsm::PyExactState>()?;
    m.add_class::<vsm::PyQuadSpring>()?;
    linarm::register(m)?;
    m.add_function(wrap_pyfunction!(atlas::workspace_atlas_modes, m)?)?;
    m.add_function(wrap_pyfunction!(atlas::vsm_design_sweep, m)?)?;
    Ok(())
}
