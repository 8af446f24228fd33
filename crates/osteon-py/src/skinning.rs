//! `osteon.skin`: linear blend and dual quaternion skinning of a mesh by a palette.

use crate::*;

pub(crate) fn palette_arg(palette: &Bound<'_, PyAny>) -> PyResult<Vec<Mat4>> {
    let (p, _) = float_array(palette, "palette", "(J, 4, 4)", 3, &[4, 4])?;
    Ok(mats_from(&p))
}

/// 4x4 matrices from numpy's row-major values (m[row][col]; glam is column-major).
pub(crate) fn mats_from(flat: &[f32]) -> Vec<Mat4> {
    flat.chunks_exact(16)
        .map(|c| Mat4::from_cols_array(&c.try_into().expect("16 values")).transpose())
        .collect()
}

pub(crate) fn skin_with(
    py: Python<'_>,
    mesh: &Mesh,
    weights: &SkinWeights,
    palette: &Bound<'_, PyAny>,
    method: osteon::skin::Method,
    normals: bool,
) -> PyResult<Py<PyAny>> {
    skin_about(py, mesh, weights, palette, method, normals, None)
}

/// [`skin_with`], with the method's preparation of the bind mesh given (the centres of
/// rotation of [`osteon::skin::Method::Cor`], direct delta mush's matrices), else made
/// here.
fn skin_about(
    py: Python<'_>,
    mesh: &Mesh,
    weights: &SkinWeights,
    palette: &Bound<'_, PyAny>,
    method: osteon::skin::Method,
    normals: bool,
    prepared: Option<&osteon::skin::Prepared>,
) -> PyResult<Py<PyAny>> {
    let pal = palette_arg(palette)?;
    let (m, w) = (mesh.inner.clone(), weights.inner.clone());
    let v = m.num_vertices();
    // Written in place into the buffers numpy will own.
    let (mut pf, mut nf) = (
        vec![0.0f32; 3 * v],
        vec![0.0f32; if normals { 3 * v } else { 0 }],
    );
    let (p, n): (&mut [Vec3], &mut [Vec3]) = (
        bytemuck::cast_slice_mut(&mut pf),
        bytemuck::cast_slice_mut(&mut nf),
    );
    // Large meshes are split over the cores (the core decides from what size).
    py.detach(|| osteon::skin::skin_mesh(&pal, &w, &m, &m.normals, method, prepared, p, n))
        .map_err(value_error)?;
    let pos = shaped(py, pf, &[v], &[3]);
    if normals {
        Ok((pos, shaped(py, nf, &[v], &[3]))
            .into_pyobject(py)?
            .into_any()
            .unbind())
    } else {
        Ok(pos.unbind())
    }
}

/// lbs(mesh, weights, palette, normals=False) -> (V, 3) positions, or (positions,
/// normals) with normals=True: linear blend skinning, v' = sum_i w_i M_i v; normals by
/// the cofactor of the blended matrix. palette: (J, 4, 4), e.g. GltfSkin.palette(pose).
#[pyfunction]
#[pyo3(signature = (mesh, weights, palette, normals=false))]
pub(crate) fn lbs(
    py: Python<'_>,
    mesh: &Mesh,
    weights: &SkinWeights,
    palette: &Bound<'_, PyAny>,
    normals: bool,
) -> PyResult<Py<PyAny>> {
    skin_with(
        py,
        mesh,
        weights,
        palette,
        osteon::skin::Method::Lbs,
        normals,
    )
}

/// dqs(mesh, weights, palette, normals=False): dual quaternion skinning, same
/// arguments and results as lbs.
#[pyfunction]
#[pyo3(signature = (mesh, weights, palette, normals=false))]
pub(crate) fn dqs(
    py: Python<'_>,
    mesh: &Mesh,
    weights: &SkinWeights,
    palette: &Bound<'_, PyAny>,
    normals: bool,
) -> PyResult<Py<PyAny>> {
    skin_with(
        py,
        mesh,
        weights,
        palette,
        osteon::skin::Method::Dqs,
        normals,
    )
}

/// centers_of_rotation(mesh, weights, sigma=0.1, max_edge=None) -> (V, 3) float32:
/// each vertex's optimized centre of rotation (Le and Hodgins 2016), the surface
/// averaged by weight similarity; computed once, then passed to cor().
#[pyfunction]
#[pyo3(signature = (mesh, weights, sigma=0.1, max_edge=None))]
pub(crate) fn centers_of_rotation(
    py: Python<'_>,
    mesh: &Mesh,
    weights: &SkinWeights,
    sigma: f32,
    max_edge: Option<f32>,
) -> PyResult<Py<PyAny>> {
    if !(sigma.is_finite() && sigma > 0.0) {
        return Err(PyValueError::new_err(format!(
            "sigma {sigma}: expected a positive number"
        )));
    }
    if let Some(e) = max_edge.filter(|e| !(e.is_finite() && *e > 0.0)) {
        return Err(PyValueError::new_err(format!(
            "max_edge {e}: expected a positive length"
        )));
    }
    let (m, w) = (mesh.inner.clone(), weights.inner.clone());
    let options = osteon::skin::CorOptions { sigma, max_edge };
    let c = py
        .detach(|| osteon::skin::centers_of_rotation(&m, &w, &options))
        .map_err(value_error)?;
    let flat: Vec<f32> = bytemuck::cast_slice(&c).to_vec();
    Ok(shaped(py, flat, &[c.len()], &[3]).unbind())
}

/// cor(mesh, weights, palette, normals=False, centers=None): skinning about optimized
/// centres of rotation, v' = R (v - c) + (sum_i w_i M_i) c with R the blended
/// rotation; same arguments and results as lbs. centers: (V, 3) from
/// centers_of_rotation (computed here when not given).
#[pyfunction]
#[pyo3(signature = (mesh, weights, palette, normals=false, centers=None))]
pub(crate) fn cor(
    py: Python<'_>,
    mesh: &Mesh,
    weights: &SkinWeights,
    palette: &Bound<'_, PyAny>,
    normals: bool,
    centers: Option<&Bound<'_, PyAny>>,
) -> PyResult<Py<PyAny>> {
    let centers = match centers {
        Some(c) => {
            let (flat, _) = float_array(c, "centers", "(V, 3)", 2, &[3])?;
            Some(
                flat.chunks_exact(3)
                    .map(|x| Vec3::new(x[0], x[1], x[2]))
                    .collect(),
            )
        }
        None => None,
    };
    let prepared = centers.map(osteon::skin::Prepared::Centers);
    skin_about(
        py,
        mesh,
        weights,
        palette,
        osteon::skin::Method::Cor,
        normals,
        prepared.as_ref(),
    )
}

/// DirectDeltaMush(mesh, weights): direct delta mush's per-vertex matrices, computed
/// once (a fifth of a second for 57k vertices); .apply(palette, normals=False) skins
/// the mesh by them, as direct_delta_mush does, without computing them again.
#[pyclass(module = "osteon.skin", frozen)]
pub(crate) struct DirectDeltaMush {
    mesh: Mesh,
    weights: SkinWeights,
    prepared: osteon::skin::Prepared,
}

#[pymethods]
impl DirectDeltaMush {
    #[new]
    fn new(py: Python<'_>, mesh: &Mesh, weights: &SkinWeights) -> PyResult<Self> {
        let (m, w) = (mesh.inner.clone(), weights.inner.clone());
        let method = osteon::skin::Method::DirectDeltaMush;
        let prepared = py
            .detach(|| osteon::skin::Prepared::new(&m, &w, method))
            .map_err(value_error)?;
        Ok(DirectDeltaMush {
            mesh: Mesh { inner: m },
            weights: SkinWeights { inner: w },
            prepared,
        })
    }

    /// apply(palette, normals=False) -> (V, 3) positions, or (positions, normals).
    #[pyo3(signature = (palette, normals=false))]
    fn apply(
        &self,
        py: Python<'_>,
        palette: &Bound<'_, PyAny>,
        normals: bool,
    ) -> PyResult<Py<PyAny>> {
        skin_about(
            py,
            &self.mesh,
            &self.weights,
            palette,
            osteon::skin::Method::DirectDeltaMush,
            normals,
            Some(&self.prepared),
        )
    }
}

/// direct_delta_mush(mesh, weights, palette, normals=False): Direct Delta Mush (Le
/// and Lewis 2019): delta mush's smoothing folded into per-vertex matrices computed
/// once (here, on each call: for many poses of one mesh, DirectDeltaMush(mesh, weights)
/// computes them once); same arguments and results as lbs.
#[pyfunction]
#[pyo3(signature = (mesh, weights, palette, normals=false))]
pub(crate) fn direct_delta_mush(
    py: Python<'_>,
    mesh: &Mesh,
    weights: &SkinWeights,
    palette: &Bound<'_, PyAny>,
    normals: bool,
) -> PyResult<Py<PyAny>> {
    skin_with(
        py,
        mesh,
        weights,
        palette,
        osteon::skin::Method::DirectDeltaMush,
        normals,
    )
}

/// delta_mush(mesh, weights, palette, normals=False): LBS corrected by Delta Mush
/// (Mancewicz et al. 2014): the skinned mesh smoothed, the rest mesh's detail put back
/// in the smoothed surface's frames; same arguments and results as lbs.
#[pyfunction]
#[pyo3(signature = (mesh, weights, palette, normals=false))]
pub(crate) fn delta_mush(
    py: Python<'_>,
    mesh: &Mesh,
    weights: &SkinWeights,
    palette: &Bound<'_, PyAny>,
    normals: bool,
) -> PyResult<Py<PyAny>> {
    skin_with(
        py,
        mesh,
        weights,
        palette,
        osteon::skin::Method::DeltaMush,
        normals,
    )
}
