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
