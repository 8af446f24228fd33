//! `osteon.rig`: a body around a skeleton, weights by bone heat or by distance.

use crate::*;

/// body(skeleton, resolution=96, thickness=1.0) -> Mesh: a closed body around the
/// skeleton's rest pose (capsules blended, marching tetrahedra).
#[pyfunction]
#[pyo3(signature = (skeleton, resolution=96, thickness=1.0))]
pub(crate) fn body(
    py: Python<'_>,
    skeleton: &Skeleton,
    resolution: usize,
    thickness: f32,
) -> PyResult<Mesh> {
    let sk = skeleton.inner.clone();
    let m = py
        .detach(|| {
            osteon::rig::body(
                &sk,
                &osteon::rig::BodyOptions {
                    resolution,
                    thickness,
                },
            )
        })
        .map_err(value_error)?;
    Ok(Mesh { inner: Arc::new(m) })
}

pub(crate) fn bind_pose(
    skeleton: &osteon::Skeleton,
    bind: Option<&Bound<'_, PyAny>>,
) -> PyResult<Vec<Vec3>> {
    match bind {
        None => Ok(osteon::rig::rest_positions(skeleton)),
        Some(b) => {
            let j = skeleton.len();
            let (v, _) = float_array(b, "joint_positions", &format!("({j}, 3)"), 2, &[3])?;
            if v.len() != 3 * j {
                return Err(PyValueError::new_err(format!(
                    "joint_positions must have shape ({j}, 3)"
                )));
            }
            Ok(v.chunks_exact(3)
                .map(|c| Vec3::new(c[0], c[1], c[2]))
                .collect())
        }
    }
}

/// heat_weights(mesh, skeleton, influences=4, joint_positions=None) -> (SkinWeights,
/// report dict): bone heat weights (Baran and Popovic 2007). joint_positions: (J, 3)
/// model-space joints of the bind pose (default: the skeleton's rest pose).
#[pyfunction]
#[pyo3(signature = (mesh, skeleton, influences=4, joint_positions=None))]
pub(crate) fn heat_weights<'py>(
    py: Python<'py>,
    mesh: &Mesh,
    skeleton: &Skeleton,
    influences: usize,
    joint_positions: Option<&Bound<'py, PyAny>>,
) -> PyResult<(SkinWeights, Bound<'py, pyo3::types::PyDict>)> {
    let pos = bind_pose(&skeleton.inner, joint_positions)?;
    let (m, sk) = (mesh.inner.clone(), skeleton.inner.clone());
    let opts = osteon::rig::HeatOptions {
        influences,
        ..Default::default()
    };
    let (w, r) = py
        .detach(|| osteon::rig::heat_weights_at(&m, &sk, &pos, &opts))
        .map_err(value_error)?;
    let d = pyo3::types::PyDict::new(py);
    d.set_item("welded_vertices", r.welded_vertices)?;
    d.set_item("degenerate_triangles", r.degenerate_triangles)?;
    d.set_item("pieces", r.pieces)?;
    d.set_item("blind_pieces", r.blind_pieces)?;
    d.set_item("blind_vertices", r.blind_vertices)?;
    Ok((SkinWeights { inner: Arc::new(w) }, d))
}

/// distance_weights(mesh, skeleton, influences=4, power=4.0, joint_positions=None) ->
/// SkinWeights: weights by inverse distance to the bones.
#[pyfunction]
#[pyo3(signature = (mesh, skeleton, influences=4, power=4.0, joint_positions=None))]
pub(crate) fn distance_weights(
    py: Python<'_>,
    mesh: &Mesh,
    skeleton: &Skeleton,
    influences: usize,
    power: f32,
    joint_positions: Option<&Bound<'_, PyAny>>,
) -> PyResult<SkinWeights> {
    let pos = bind_pose(&skeleton.inner, joint_positions)?;
    let (m, sk) = (mesh.inner.clone(), skeleton.inner.clone());
    let w = py
        .detach(|| osteon::rig::distance_weights_at(&m, &sk, &pos, power, influences))
        .map_err(value_error)?;
    Ok(SkinWeights { inner: Arc::new(w) })
}

/// An axis as a sequence of three numbers or a float32 array (3,).
fn axis_arg(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec3> {
    if let Ok(v) = obj.extract::<Vec<f32>>() {
        return match v[..] {
            [x, y, z] => Ok(Vec3::new(x, y, z)),
            _ => Err(PyValueError::new_err(format!(
                "{name} must have 3 numbers, got {}",
                v.len()
            ))),
        };
    }
    crate::deform::vec3_arg(obj, name)
}

/// skeleton_of(mesh, up=(0, 1, 0), front=(0, 0, 1), plain=False) -> (Skeleton, dict):
/// the skeleton of a bare mesh (its curve skeleton by mesh contraction, and the
/// humanoid template fitted into it when the shape is one; `plain`: the curve's own
/// joints), in the mesh's rest pose. The dict says what was done (`humanoid`: the
/// rest pose or None, `not_humanoid`: why, `remeshed`, `rounds`, `nodes`, ...).
#[pyfunction]
#[pyo3(signature = (mesh, up=None, front=None, plain=false))]
pub(crate) fn skeleton_of<'py>(
    py: Python<'py>,
    mesh: &Mesh,
    up: Option<&Bound<'py, PyAny>>,
    front: Option<&Bound<'py, PyAny>>,
    plain: bool,
) -> PyResult<(Skeleton, Bound<'py, pyo3::types::PyDict>)> {
    let up = up.map_or(Ok(Vec3::Y), |u| axis_arg(u, "up"))?;
    let front = front.map_or(Ok(Vec3::Z), |f| axis_arg(f, "front"))?;
    let want = if plain {
        osteon::skeletonize::Want::Curve
    } else {
        osteon::skeletonize::Want::Auto
    };
    let m = mesh.inner.clone();
    let found = py
        .detach(|| osteon::skeletonize::skeleton_of(&m, &Default::default(), want, up, front))
        .map_err(value_error)?;
    let r = &found.report;
    let d = pyo3::types::PyDict::new(py);
    match &found.humanoid {
        Ok(h) => {
            d.set_item("humanoid", format!("{:?}", h.rest_pose))?;
            d.set_item("confidence", h.confidence)?;
        }
        Err(e) => {
            d.set_item("humanoid", py.None())?;
            d.set_item("not_humanoid", e.to_string())?;
        }
    }
    d.set_item("remeshed", r.remeshed.as_ref().map(|w| w.to_string()))?;
    d.set_item("holes_closed", r.holes_closed)?;
    d.set_item("contracted_vertices", r.contracted_vertices)?;
    d.set_item("rounds", r.rounds)?;
    d.set_item("nodes", r.nodes)?;
    d.set_item("pieces", r.pieces)?;
    d.set_item("seconds", r.seconds)?;
    Ok((
        Skeleton {
            inner: Arc::new(found.skeleton),
        },
        d,
    ))
}

/// retarget(clip, skeleton) -> Clip: the clip carried onto another skeleton by joint
/// names (then roles: `LeftUpLeg`, `lHip`, `thigh_l` are one joint), the rest poses'
/// difference removed, the root's travel scaled by the hips' heights.
#[pyfunction]
pub(crate) fn retarget(py: Python<'_>, clip: &Clip, skeleton: &Skeleton) -> PyResult<Clip> {
    let (c, sk) = (clip.inner.clone(), skeleton.inner.clone());
    let out = py
        .detach(|| osteon::retarget::retarget(&c, &sk))
        .map_err(value_error)?;
    Ok(Clip {
        skeleton: skeleton.inner.clone(),
        inner: Arc::new(out.clip),
        warnings: Vec::new(),
    })
}
