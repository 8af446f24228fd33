//! `osteon.ik`: inverse kinematics on a pose (several targets) and many targets for one
//! chain (on all cores).

use crate::*;
use osteon::ik::{self as core_ik, ChainSolver, Limits, Method, SolveOptions};

fn method_of(m: &str) -> PyResult<Method> {
    Ok(match m {
        "fabrik" => Method::Fabrik,
        "ccd" => Method::Ccd,
        "dls" => Method::Dls,
        "two-bone" | "two_bone" => Method::TwoBone,
        other => {
            return Err(PyValueError::new_err(format!(
                "method must be 'fabrik', 'ccd', 'dls' or 'two-bone', got {other:?}"
            )))
        }
    })
}

/// A joint given by name or index.
fn joint_of(sk: &osteon::Skeleton, j: &Bound<'_, PyAny>) -> PyResult<usize> {
    if let Ok(i) = j.extract::<usize>() {
        if i < sk.len() {
            return Ok(i);
        }
        return Err(PyIndexError::new_err(format!(
            "joint {i} does not exist: the skeleton has {} joints",
            sk.len()
        )));
    }
    let name: String = j.extract()?;
    sk.find(&name)
        .ok_or_else(|| PyKeyError::new_err(format!("no joint named {name:?}")))
}

/// `limits`: None (free joints), "dof" (the skeleton's own: one-channel joints are
/// hinges) or a Clip (the ranges it uses).
fn limits_of(sk: &osteon::Skeleton, limits: Option<&Bound<'_, PyAny>>) -> PyResult<Option<Limits>> {
    let Some(l) = limits else { return Ok(None) };
    if l.is_none() {
        return Ok(None);
    }
    if let Ok(c) = l.extract::<PyRef<'_, Clip>>() {
        if !c.inner.skeleton().same_hierarchy(sk) {
            return Err(PyValueError::new_err(
                "the limits' clip is of another skeleton",
            ));
        }
        return Ok(Some(Limits::from_clip(&c.inner)));
    }
    match l.extract::<String>().as_deref() {
        Ok("dof") => Ok(Some(Limits::from_skeleton(sk))),
        _ => Err(PyValueError::new_err(
            "limits must be None, 'dof' (the skeleton's degrees of freedom) or a Clip (the ranges it uses)",
        )),
    }
}

/// How a solve ended, as `info` reports it: error, iterations, converged.
fn solution_dict<'py>(
    py: Python<'py>,
    s: &core_ik::Solution,
) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
    let d = pyo3::types::PyDict::new(py);
    d.set_item("error", s.error)?;
    d.set_item("iterations", s.iterations)?;
    d.set_item("converged", s.converged)?;
    Ok(d)
}

/// solve(skeleton, pose, targets, method="fabrik", limits=None, iterations=100,
/// tolerance=1e-4, roots=None, orientations=None, translate_root=False) -> (Pose, info)
///
/// targets: dict joint name (or index) -> (x, y, z) in the model's space. With
/// "fabrik" or "dls", several targets (or any orientation) are solved together over
/// the sub-tree from their lowest common ancestor (or the one root all of them name);
/// otherwise each moves its own chain, from just below the nearest branching ancestor
/// (a hand: from the clavicle) or from roots[name], one after the other.
/// orientations: dict joint -> (x, y, z, w), the model rotation that target's joint
/// must also take. translate_root: the chain's (sub-tree's) first joint may also move
/// when the rotations alone cannot reach. info: dict name -> {"error", "iterations",
/// "converged"}.
#[pyfunction]
#[pyo3(signature = (skeleton, pose, targets, method="fabrik", limits=None, iterations=100, tolerance=1e-4, roots=None, orientations=None, translate_root=false))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn solve<'py>(
    py: Python<'py>,
    skeleton: &Skeleton,
    pose: &Pose,
    targets: &Bound<'py, pyo3::types::PyDict>,
    method: &str,
    limits: Option<&Bound<'py, PyAny>>,
    iterations: usize,
    tolerance: f32,
    roots: Option<&Bound<'py, pyo3::types::PyDict>>,
    orientations: Option<&Bound<'py, pyo3::types::PyDict>>,
    translate_root: bool,
) -> PyResult<(Pose, Bound<'py, pyo3::types::PyDict>)> {
    let sk = skeleton.inner.clone();
    if !pose.skeleton.same_hierarchy(&sk) {
        return Err(PyValueError::new_err(
            "the pose belongs to another skeleton",
        ));
    }
    let options = SolveOptions {
        method: method_of(method)?,
        tolerance,
        iterations,
        translate_root,
    };
    let limits = limits_of(&sk, limits)?;
    let mut goals = Vec::new();
    for (k, v) in targets.iter() {
        let t: (f32, f32, f32) = v
            .extract()
            .map_err(|_| PyTypeError::new_err("each target must be a point (x, y, z)"))?;
        let mut g = core_ik::Target::at(joint_of(&sk, &k)?, Vec3::new(t.0, t.1, t.2));
        if let Some(root) = roots.and_then(|r| r.get_item(&k).ok().flatten()) {
            g.root = Some(joint_of(&sk, &root)?);
        }
        goals.push(g);
    }
    for (k, v) in orientations.into_iter().flat_map(|o| o.iter()) {
        let tip = joint_of(&sk, &k)?;
        let q: (f32, f32, f32, f32) = v.extract().map_err(|_| {
            PyTypeError::new_err("each orientation must be a quaternion (x, y, z, w)")
        })?;
        let q = Quat::from_xyzw(q.0, q.1, q.2, q.3);
        if !(q.is_finite() && q.length() > 1e-6) {
            return Err(PyValueError::new_err(format!(
                "the orientation of {} is not a rotation: {q}",
                sk.name(tip)
            )));
        }
        let g = goals.iter_mut().find(|g| g.tip == tip).ok_or_else(|| {
            PyValueError::new_err(format!("{} has an orientation but no target", sk.name(tip)))
        })?;
        g.orientation = Some(q.normalize());
    }
    let mut solver = core_ik::PoseSolver::new(&sk, &goals, options.method, limits.as_ref())
        .map_err(value_error)?;
    let mut out = pose.pose.clone();
    let none = core_ik::Solution {
        error: 0.0,
        iterations: 0,
        converged: false,
    };
    let mut sols = vec![none; goals.len()];
    py.detach(|| solver.solve(&sk, &mut out, &goals, &options, &mut sols))
        .map_err(value_error)?;
    let info = pyo3::types::PyDict::new(py);
    for (g, s) in goals.iter().zip(&sols) {
        info.set_item(sk.name(g.tip), solution_dict(py, s)?)?;
    }
    Ok((
        Pose {
            skeleton: sk,
            pose: out,
        },
        info,
    ))
}

/// solve_chains(skeleton, pose, root, tip, targets, method="fabrik", limits=None,
/// iterations=100, tolerance=1e-4) -> (rotations, errors, iterations)
///
/// Many targets for the chain from `root` (which rotates too) to `tip` (names or
/// indices; the tip may be an end site), each solved from `pose`: targets (N, 3)
/// float32 or float64; rotations (N, J, 4) local quaternions (x, y, z, w) of every
/// joint of the skeleton (those off the chain as in `pose`), errors (N,) distances
/// from the tip to its target, iterations (N,). On all cores, the interpreter free.
#[pyfunction]
#[pyo3(signature = (skeleton, pose, root, tip, targets, method="fabrik", limits=None, iterations=100, tolerance=1e-4))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn solve_chains<'py>(
    py: Python<'py>,
    skeleton: &Skeleton,
    pose: &Pose,
    root: &Bound<'py, PyAny>,
    tip: &Bound<'py, PyAny>,
    targets: &Bound<'py, PyAny>,
    method: &str,
    limits: Option<&Bound<'py, PyAny>>,
    iterations: usize,
    tolerance: f32,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let sk = skeleton.inner.clone();
    if !pose.skeleton.same_hierarchy(&sk) {
        return Err(PyValueError::new_err(
            "the pose belongs to another skeleton",
        ));
    }
    let (flat, shape) = float_array(targets, "targets", "(N, 3)", 2, &[3])?;
    let ts = vec3s_from(&flat, "targets")?;
    let options = SolveOptions {
        method: method_of(method)?,
        tolerance,
        iterations,
        ..Default::default()
    };
    let limits = limits_of(&sk, limits)?;
    let chain =
        core_ik::Chain::new(&sk, joint_of(&sk, root)?, joint_of(&sk, tip)?).map_err(value_error)?;
    let solver = ChainSolver::new(&sk, chain, limits.as_ref()).map_err(value_error)?;
    let base = solver.base(&sk, &pose.pose);
    let joints = solver.chain().joints().to_vec();
    let start: Vec<Quat> = joints.iter().map(|&j| pose.pose.rotations[j]).collect();
    let n = shape[0];
    let c = joints.len();
    let mut local = vec![Quat::IDENTITY; n * c];
    let mut sols = vec![
        core_ik::Solution {
            error: 0.0,
            iterations: 0,
            converged: false
        };
        n
    ];
    py.detach(|| core_ik::solve_many(&solver, &base, &start, &ts, &options, &mut local, &mut sols))
        .map_err(value_error)?;
    let j = sk.len();
    let mut rot = Vec::with_capacity(n * j * 4);
    for t in 0..n {
        let mut row = pose.pose.rotations.clone();
        for (k, &jj) in joints.iter().enumerate() {
            row[jj] = local[t * c + k];
        }
        rot.extend(row.iter().flat_map(|q| q.to_array()));
    }
    let errors = shaped(py, sols.iter().map(|s| s.error).collect(), &[n], &[]);
    let its: Vec<i64> = sols.iter().map(|s| s.iterations as i64).collect();
    let its = numpy::ndarray::Array1::from(its)
        .into_pyarray(py)
        .into_any();
    Ok((shaped(py, rot, &[n, j], &[4]), errors, its))
}

/// footlock(clip, joints=None) -> (Clip, report)
///
/// The clip with its feet pinned where they landed during each contact (found from
/// height and speed), by two-bone IK on each leg; joints: the foot joints (names or
/// indices; default found by name, else by shape). report: a list of dicts, one a
/// contact: foot, start, end (frames), sliding_before, sliding_after.
#[pyfunction]
#[pyo3(signature = (clip, joints=None))]
pub(crate) fn footlock<'py>(
    py: Python<'py>,
    clip: &Clip,
    joints: Option<Vec<Bound<'py, PyAny>>>,
) -> PyResult<(Clip, Bound<'py, pyo3::types::PyList>)> {
    let sk = clip.inner.skeleton();
    let feet = match joints {
        Some(j) => Some(
            j.iter()
                .map(|x| joint_of(sk, x))
                .collect::<PyResult<Vec<_>>>()?,
        ),
        None => None,
    };
    let c = clip.inner.clone();
    let (out, contacts) = py
        .detach(|| osteon::ik::footlock::footlock(&c, feet.as_deref(), &Default::default()))
        .map_err(value_error)?;
    let report = pyo3::types::PyList::empty(py);
    for k in &contacts {
        let d = pyo3::types::PyDict::new(py);
        d.set_item("foot", sk.name(k.foot))?;
        d.set_item("start", k.start)?;
        d.set_item("end", k.end)?;
        d.set_item("sliding_before", k.sliding_before)?;
        d.set_item("sliding_after", k.sliding_after)?;
        report.append(d)?;
    }
    Ok((Clip::wrap(out, Vec::new()), report))
}
