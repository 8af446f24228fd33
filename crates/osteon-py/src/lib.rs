//! Python bindings: `import osteon`. Whole arrays in and out (numpy, float32 unless
//! asked otherwise, C-contiguous), so that no loop over frames is ever needed in
//! Python. Every array returned is a copy: changing it never changes the clip. The
//! module holds no animation math: it converts arguments, calls the core, converts
//! results; the interpreter lock is released while the core works.
//!
//! One module a part of the core: `arrays` (numpy in and out, errors), `skeleton`
//! (skeletons, poses), `clip` (clips, BVH), `gltf` (glTF, meshes, weights, skins),
//! `skinning` (osteon.skin), `rigging` (osteon.rig), `ik` (osteon.ik), `motion`
//! (osteon.motion), `dataset` (osteon.dataset's core calls), `deform` (osteon.deform), `volumes` (osteon.volumes, and osteon.deform's muscles
//! and springs).

mod arrays;
mod clip;
mod dataset;
mod deform;
mod gltf;
mod ik;
mod motion;
mod rigging;
mod skeleton;
mod skinning;
mod volumes;

pub(crate) use arrays::*;
pub(crate) use clip::*;
pub(crate) use gltf::*;
pub(crate) use rigging::*;
pub(crate) use skeleton::*;
pub(crate) use skinning::*;

pub(crate) use numpy::ndarray::{Array1, Array2, ArrayD, IxDyn};

/// The module's own allocations (clips, meshes, the arrays handed to numpy) come from
/// mimalloc, which keeps freed memory for a while: reading file after file, the
/// large buffers reuse pages the process already has, where the system allocator
/// gives them back and the kernel must fault and zero them again (a third of the
/// time of `read_bvh` + `world_positions` on a 3 MB file here).
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;
pub(crate) use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyReadonlyArrayDyn, PyUntypedArrayMethods,
};
pub(crate) use osteon::glam::{Mat4, Quat, Vec3};
pub(crate) use osteon::io::bvh::{self, ReadOptions};
pub(crate) use osteon::{Channel, ChannelLayout, JointDef, PositionMode, Wrap};
pub(crate) use pyo3::exceptions::{
    PyFileNotFoundError, PyIndexError, PyKeyError, PyOSError, PyTypeError, PyValueError,
};
pub(crate) use pyo3::prelude::*;
pub(crate) use pyo3::types::PyBytes;
pub(crate) use std::mem::MaybeUninit;
pub(crate) use std::sync::Arc;

/// The `osteon` command line on `argv` (program name first); returns the exit code.
#[pyfunction]
fn cli_main(py: Python<'_>, argv: Vec<String>) -> u8 {
    py.detach(|| osteon_cli::run(argv))
}

#[pymodule]
fn _osteon(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("ParseError", m.py().get_type::<ParseError>())?;
    m.add_class::<Skeleton>()?;
    m.add_class::<Pose>()?;
    m.add_class::<Clip>()?;
    m.add_function(wrap_pyfunction!(read_bvh, m)?)?;
    m.add_function(wrap_pyfunction!(parse_bvh, m)?)?;
    m.add_function(wrap_pyfunction!(example, m)?)?;
    m.add_function(wrap_pyfunction!(pose_distance, m)?)?;
    m.add_function(wrap_pyfunction!(cli_main, m)?)?;
    m.add_class::<Mesh>()?;
    m.add_class::<SkinWeights>()?;
    m.add_class::<GltfSkin>()?;
    m.add_class::<Gltf>()?;
    m.add_function(wrap_pyfunction!(read_gltf, m)?)?;
    m.add_function(wrap_pyfunction!(read_obj, m)?)?;
    m.add_function(wrap_pyfunction!(write_gltf, m)?)?;
    m.add_function(wrap_pyfunction!(deform::read_pc2, m)?)?;
    m.add_function(wrap_pyfunction!(deform::write_pc2, m)?)?;
    m.add_function(wrap_pyfunction!(deform::read_obj_sequence, m)?)?;
    m.add_function(wrap_pyfunction!(deform::read_sequence, m)?)?;
    // osteon.skin: the skinning kernels.
    let skin = PyModule::new(m.py(), "skin")?;
    skin.add_function(wrap_pyfunction!(lbs, &skin)?)?;
    skin.add_function(wrap_pyfunction!(dqs, &skin)?)?;
    skin.add_function(wrap_pyfunction!(skinning::cor, &skin)?)?;
    skin.add_function(wrap_pyfunction!(skinning::delta_mush, &skin)?)?;
    skin.add_function(wrap_pyfunction!(skinning::direct_delta_mush, &skin)?)?;
    skin.add_class::<skinning::DirectDeltaMush>()?;
    skin.add_function(wrap_pyfunction!(skinning::centers_of_rotation, &skin)?)?;
    m.add_submodule(&skin)?;
    // osteon.rig: a body and weights for a bare skeleton, a skeleton for a bare mesh.
    let rig = PyModule::new(m.py(), "rig")?;
    rig.add_function(wrap_pyfunction!(body, &rig)?)?;
    rig.add_function(wrap_pyfunction!(heat_weights, &rig)?)?;
    rig.add_function(wrap_pyfunction!(distance_weights, &rig)?)?;
    rig.add_function(wrap_pyfunction!(skeleton_of, &rig)?)?;
    rig.add_function(wrap_pyfunction!(retarget, &rig)?)?;
    m.add_submodule(&rig)?;
    // osteon.ik: inverse kinematics.
    let ik = PyModule::new(m.py(), "ik")?;
    ik.add_function(wrap_pyfunction!(ik::solve, &ik)?)?;
    ik.add_function(wrap_pyfunction!(ik::solve_chains, &ik)?)?;
    ik.add_function(wrap_pyfunction!(ik::footlock, &ik)?)?;
    m.add_submodule(&ik)?;
    // osteon.motion: motion graphs.
    let motion = PyModule::new(m.py(), "motion")?;
    motion.add_class::<motion::Graph>()?;
    motion.add_class::<motion::MatchingDatabase>()?;
    motion.add_function(wrap_pyfunction!(motion::distance_matrix, &motion)?)?;
    motion.add_function(wrap_pyfunction!(motion::_window_positions, &motion)?)?;
    motion.add_function(wrap_pyfunction!(motion::_distance_block, &motion)?)?;
    m.add_submodule(&motion)?;
    // osteon.deform: free-form deformation.
    let deform = PyModule::new(m.py(), "deform")?;
    deform.add_class::<deform::Lattice>()?;
    deform.add_function(wrap_pyfunction!(deform::ffd, &deform)?)?;
    deform.add_function(wrap_pyfunction!(deform::morph, &deform)?)?;
    deform.add_function(wrap_pyfunction!(deform::fit_rig, &deform)?)?;
    deform.add_function(wrap_pyfunction!(deform::wrinkle, &deform)?)?;
    deform.add_class::<volumes::Jiggle>()?;
    deform.add_class::<volumes::Muscles>()?;
    deform.add_function(wrap_pyfunction!(volumes::jiggle_strength, &deform)?)?;
    m.add_submodule(&deform)?;
    // osteon.volumes: bounding volumes per bone, ray picking, contacts.
    let vols = PyModule::new(m.py(), "volumes")?;
    vols.add_class::<volumes::Volumes>()?;
    vols.add_function(wrap_pyfunction!(volumes::fit, &vols)?)?;
    m.add_submodule(&vols)?;
    // osteon.dataset's core calls (the orchestration is Python's).
    let d = PyModule::new(m.py(), "_dataset")?;
    d.add_class::<dataset::Planner>()?;
    d.add_function(wrap_pyfunction!(dataset::_dataset_options, &d)?)?;
    d.add_function(wrap_pyfunction!(dataset::_dataset_expand, &d)?)?;
    d.add_function(wrap_pyfunction!(dataset::_dataset_build, &d)?)?;
    d.add_function(wrap_pyfunction!(dataset::_dataset_scan, &d)?)?;
    d.add_function(wrap_pyfunction!(dataset::_dataset_write_task, &d)?)?;
    m.add_submodule(&d)?;
    Ok(())
}
