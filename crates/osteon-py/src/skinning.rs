//! `osteon.skin`: linear blend and dual quaternion skinning of a mesh by a palette.

use crate::*;

pub(crate) fn palette_arg(palette: &Bound<'_, PyAny>) -> PyResult<Vec<Mat4>> {
    let (p, _) = float_array(palette, "palette", "(J, 4, 4)", 3, &[4, 4])?;
    // numpy matrices are m[row][col]; glam is column-major.
    Ok(p.chunks_exact(16)
        .map(|c| Mat4::from_cols_array(&c.try_into().expect("16 values")).transpose())
        .collect())
}

pub(crate) fn skin_with(
    py: Python<'_>,
    mesh: &Mesh,
    weights: &SkinWeights,
    palette: &Bound<'_, PyAny>,
    method: osteon::skin::Method,
    normals: bool,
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
    let src_n: &[Vec3] = if normals { &m.normals } else { &[] };
    // Large meshes are split over the cores (the core decides from what size).
    py.detach(|| match method {
        osteon::skin::Method::Lbs => osteon::skin::lbs::lbs_parallel(
            &pal,
            &w,
            &m.positions,
            src_n,
            p,
            n,
            osteon::skin::NormalMode::Cofactor,
        ),
        osteon::skin::Method::Dqs => osteon::skin::dqs::dqs_parallel(
            &osteon::skin::DqsPalette::new(&pal),
            &w,
            &m.positions,
            src_n,
            p,
            n,
        ),
    })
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
