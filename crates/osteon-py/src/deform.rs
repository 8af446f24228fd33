//! `osteon.deform`: free-form deformation (a lattice's control points moving the
//! points inside it), numpy in and out.

use crate::*;
use osteon::deform as d;

pub(crate) fn vec3_arg(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec3> {
    let (v, _) = float_array(obj, name, "(3,)", 1, &[3])?;
    Ok(Vec3::new(v[0], v[1], v[2]))
}

fn points_arg(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<Vec3>> {
    let (v, _) = float_array(obj, name, "(N, 3)", 2, &[3])?;
    vec3s_from(&v, name)
}

/// The control points `(l+1, m+1, n+1, 3)` as a flat list, `k` fastest, and their
/// shape.
fn control_arg(obj: &Bound<'_, PyAny>) -> PyResult<(Vec<Vec3>, [usize; 3])> {
    let (v, shape) = float_array(obj, "control", "(l+1, m+1, n+1, 3)", 4, &[3])?;
    if shape[..3].iter().any(|&s| s < 2) {
        return Err(PyValueError::new_err(format!(
            "control must have at least 2 points along each axis, got shape {shape:?}"
        )));
    }
    Ok((vec3s_from(&v, "control")?, [shape[0], shape[1], shape[2]]))
}

fn deform_error(e: d::DeformError) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// ffd(points, box_min, box_max, control) -> (N, 3): `points` moved by the lattice
/// over the box whose control points are `control` (l+1, m+1, n+1, 3) (Sederberg and
/// Parry 1986; points outside the box are clamped onto it).
#[pyfunction]
pub(crate) fn ffd<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    box_min: &Bound<'py, PyAny>,
    box_max: &Bound<'py, PyAny>,
    control: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyAny>> {
    let p = points_arg(points, "points")?;
    let (lo, hi) = (vec3_arg(box_min, "box_min")?, vec3_arg(box_max, "box_max")?);
    let (c, shape) = control_arg(control)?;
    let out = py
        .detach(|| d::ffd(&p, lo, hi, shape, &c))
        .map_err(deform_error)?;
    Ok(vec3_array(py, &out, &[out.len()]))
}

/// A lattice over a box: Lattice(box_min, box_max, divisions=(l, m, n)).
#[pyclass(module = "osteon.deform", frozen)]
pub(crate) struct Lattice {
    inner: d::Lattice,
}

#[pymethods]
impl Lattice {
    #[new]
    fn new(
        box_min: &Bound<'_, PyAny>,
        box_max: &Bound<'_, PyAny>,
        divisions: (usize, usize, usize),
    ) -> PyResult<Lattice> {
        let (lo, hi) = (vec3_arg(box_min, "box_min")?, vec3_arg(box_max, "box_max")?);
        let inner = d::Lattice::new(lo, hi, [divisions.0, divisions.1, divisions.2])
            .map_err(deform_error)?;
        Ok(Lattice { inner })
    }

    /// Lattice.around(points, divisions, margin=0.05): the box around the points,
    /// grown by `margin` of its diagonal.
    #[staticmethod]
    #[pyo3(signature = (points, divisions, margin=0.05))]
    fn around(
        points: &Bound<'_, PyAny>,
        divisions: (usize, usize, usize),
        margin: f32,
    ) -> PyResult<Lattice> {
        let p = points_arg(points, "points")?;
        let inner = d::Lattice::around(&p, [divisions.0, divisions.1, divisions.2], margin)
            .map_err(deform_error)?;
        Ok(Lattice { inner })
    }

    #[getter]
    fn box_min<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        vec3_array(py, &[self.inner.min], &[])
    }

    #[getter]
    fn box_max<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        vec3_array(py, &[self.inner.max], &[])
    }

    #[getter]
    fn divisions(&self) -> (usize, usize, usize) {
        let [a, b, c] = self.inner.divisions;
        (a, b, c)
    }

    /// The rest control points (l+1, m+1, n+1, 3): evenly spaced over the box; they
    /// give every point back.
    #[getter]
    fn rest_control<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        let [a, b, c] = self.inner.shape();
        vec3_array(py, &self.inner.rest_control(), &[a, b, c])
    }

    /// deform(points, control) -> (N, 3): the points moved by `control`.
    fn deform<'py>(
        &self,
        py: Python<'py>,
        points: &Bound<'py, PyAny>,
        control: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let p = points_arg(points, "points")?;
        let (c, shape) = control_arg(control)?;
        if shape != self.inner.shape() {
            return Err(PyValueError::new_err(format!(
                "control must have shape {:?} + (3,) for this lattice, got {shape:?}",
                self.inner.shape()
            )));
        }
        let mut out = vec![Vec3::ZERO; p.len()];
        py.detach(|| self.inner.embed(&p).deform(&c, &mut out))
            .map_err(deform_error)?;
        Ok(vec3_array(py, &out, &[out.len()]))
    }

    fn __repr__(&self) -> String {
        let [a, b, c] = self.inner.divisions;
        format!(
            "<osteon.deform.Lattice {a}x{b}x{c} over {} to {}>",
            self.inner.min, self.inner.max
        )
    }
}

/// morph(mesh, weights, positions, normals=None) -> Mesh: blend shapes, `v = v0 +
/// sum_t w_t dv_t` (normals likewise, renormalised); `positions` and `normals` the
/// targets' deltas (T, V, 3), as Gltf.morph_targets gives them; stored sparsely.
#[pyfunction]
#[pyo3(signature = (mesh, weights, positions, normals=None))]
pub(crate) fn morph(
    py: Python<'_>,
    mesh: &Mesh,
    weights: &Bound<'_, PyAny>,
    positions: &Bound<'_, PyAny>,
    normals: Option<&Bound<'_, PyAny>>,
) -> PyResult<Mesh> {
    let v = mesh.inner.num_vertices();
    let (w, wshape) = float_array(weights, "weights", "(T,)", 1, &[])?;
    let t = wshape[0];
    let expected = format!("({t}, {v}, 3)");
    let (p, pshape) = float_array(positions, "positions", &expected, 3, &[v, 3])?;
    if pshape[0] != t {
        return Err(PyValueError::new_err(format!(
            "positions must have shape {expected}, got {pshape:?}"
        )));
    }
    let n = match normals {
        Some(n) => {
            let (n, nshape) = float_array(n, "normals", &expected, 3, &[v, 3])?;
            if nshape[0] != t {
                return Err(PyValueError::new_err(format!(
                    "normals must have shape {expected}, got {nshape:?}"
                )));
            }
            vec3s_from(&n, "normals")?
        }
        None => Vec::new(),
    };
    let p = vec3s_from(&p, "positions")?;
    let dense: Vec<osteon::io::gltf::MorphTarget> = (0..t)
        .map(|k| osteon::io::gltf::MorphTarget {
            positions: p[k * v..(k + 1) * v].to_vec(),
            normals: if n.is_empty() {
                Vec::new()
            } else {
                n[k * v..(k + 1) * v].to_vec()
            },
            tangents: Vec::new(),
        })
        .collect();
    let base = mesh.inner.clone();
    let out = py
        .detach(|| {
            let targets = d::MorphTargets::from_dense(v, &dense)?;
            d::morph_mesh(&base, &targets, &w)
        })
        .map_err(deform_error)?;
    Ok(Mesh {
        inner: Arc::new(out),
    })
}

/// read_pc2(path) -> (positions (S, P, 3), start, rate): a PC2 point cache (a mesh
/// sequence: S samples of P points, from frame `start`, `rate` frames apart).
#[pyfunction]
pub(crate) fn read_pc2<'py>(
    py: Python<'py>,
    path: std::path::PathBuf,
) -> PyResult<(Bound<'py, PyAny>, f32, f32)> {
    let c = py
        .detach(|| osteon::io::pc2::read_pc2(&path))
        .map_err(|e| io_error(py, e))?;
    Ok((
        vec3_array(py, &c.positions, &[c.samples(), c.points]),
        c.start,
        c.rate,
    ))
}

/// write_pc2(path, positions, start=0.0, rate=1.0): `positions` (S, P, 3) as a PC2
/// point cache (what Blender's Mesh Cache modifier and 3ds Max read).
#[pyfunction]
#[pyo3(signature = (path, positions, start=0.0, rate=1.0))]
pub(crate) fn write_pc2(
    py: Python<'_>,
    path: std::path::PathBuf,
    positions: &Bound<'_, PyAny>,
    start: f32,
    rate: f32,
) -> PyResult<()> {
    let (v, shape) = float_array(positions, "positions", "(S, P, 3)", 3, &[3])?;
    if !(start.is_finite() && rate.is_finite()) {
        return Err(PyValueError::new_err("start and rate must be finite"));
    }
    let c = osteon::io::pc2::PointCache {
        start,
        rate,
        points: shape[1],
        positions: vec3s_from(&v, "positions")?,
    };
    py.detach(|| osteon::io::pc2::write_pc2(&path, &c))
        .map_err(|e| io_error(py, e))
}

/// read_obj_sequence(paths) -> (Mesh, positions (S, P, 3)): numbered OBJ files as a
/// mesh sequence (the first file's mesh, every file's points; all must be that mesh).
#[pyfunction]
pub(crate) fn read_obj_sequence<'py>(
    py: Python<'py>,
    paths: Vec<std::path::PathBuf>,
) -> PyResult<(Mesh, Bound<'py, PyAny>)> {
    let (m, c) = py
        .detach(|| osteon::io::pc2::read_obj_sequence(&paths))
        .map_err(|e| io_error(py, e))?;
    Ok((
        Mesh { inner: Arc::new(m) },
        vec3_array(py, &c.positions, &[c.samples(), c.points]),
    ))
}

/// fit_rig(rest, frames, bones, influences=4, iterations=30) -> (weights, transforms,
/// centres, rms): a skinned rig fitted to a mesh sequence (smooth skinning
/// decomposition with rigid bones, Le and Deng 2012). `rest` (N, 3) the bind pose,
/// `frames` (F, N, 3) the sequence; `weights` a SkinWeights over the bones,
/// `transforms` (F, B, 4, 4) each bone's rigid skinning matrix a frame (rest to
/// frame: `frames[t, i] ~ sum_j w_ij transforms[t, j] @ rest[i]`), `centres` (B, 3)
/// each bone's centre at rest, `rms` the root mean square error.
#[pyfunction]
#[pyo3(signature = (rest, frames, bones, influences=4, iterations=30))]
pub(crate) fn fit_rig<'py>(
    py: Python<'py>,
    rest: &Bound<'py, PyAny>,
    frames: &Bound<'py, PyAny>,
    bones: usize,
    influences: usize,
    iterations: usize,
) -> PyResult<(SkinWeights, Bound<'py, PyAny>, Bound<'py, PyAny>, f64)> {
    let r = points_arg(rest, "rest")?;
    let n = r.len();
    let (f, shape) = float_array(frames, "frames", &format!("(F, {n}, 3)"), 3, &[n, 3])?;
    let f = vec3s_from(&f, "frames")?;
    let options = d::FitOptions {
        influences,
        iterations,
        ..d::FitOptions::new(bones)
    };
    let fit = py
        .detach(|| d::fit_rig(&r, &f, &options))
        .map_err(deform_error)?;
    let palettes: Vec<Mat4> = (0..fit.frames()).flat_map(|t| fit.palette(t)).collect();
    Ok((
        SkinWeights {
            inner: Arc::new(fit.weights.clone()),
        },
        mat_array(py, &palettes, &[shape[0], bones]),
        vec3_array(py, &fit.centres, &[bones]),
        fit.rms(),
    ))
}

/// read_sequence(path, animation=None, fps=None) -> (Mesh or None, positions (F, N, 3),
/// fps or None): a mesh sequence from a PC2 file (points only: no mesh), a folder of
/// OBJ files (in the order of the numbers in their names), or a glTF animation
/// (every mesh placed as `osteon skin` places it, sampled at `fps` or its own rate).
#[pyfunction]
#[pyo3(signature = (path, animation=None, fps=None))]
pub(crate) fn read_sequence<'py>(
    py: Python<'py>,
    path: std::path::PathBuf,
    animation: Option<String>,
    fps: Option<f64>,
) -> PyResult<(Option<Mesh>, Bound<'py, PyAny>, Option<f64>)> {
    let s = py
        .detach(|| d::sequence::read_sequence(&path, animation.as_deref(), fps))
        .map_err(|e| match e {
            d::sequence::SequenceError::Io(e) => io_error(py, e),
            e => value_error(e),
        })?;
    Ok((
        s.mesh.map(|m| Mesh { inner: Arc::new(m) }),
        vec3_array(
            py,
            &s.frames.positions,
            &[s.frames.samples(), s.frames.points],
        ),
        s.fps,
    ))
}

/// wrinkle(rest, positions, normals, path, radius, waves=3) -> (positions, amplitude):
/// dynamic wrinkles (Larboulette and Cani 2004) on a deformed mesh: `path` the
/// vertices of a curve across the folds (K,), `rest` (N, 3) the rest mesh they
/// number, `positions` and `normals` (N, 3) the deformed mesh; the folds rise along
/// the normals just enough that the curve keeps its rest length (amplitude 0 where it
/// is not compressed), within `radius` of the curve at rest.
#[pyfunction]
#[pyo3(signature = (rest, positions, normals, path, radius, waves=3))]
pub(crate) fn wrinkle<'py>(
    py: Python<'py>,
    rest: &Bound<'py, PyAny>,
    positions: &Bound<'py, PyAny>,
    normals: &Bound<'py, PyAny>,
    path: Vec<u32>,
    radius: f32,
    waves: usize,
) -> PyResult<(Bound<'py, PyAny>, f32)> {
    let r = points_arg(rest, "rest")?;
    let mut p = points_arg(positions, "positions")?;
    let n = points_arg(normals, "normals")?;
    let h = py
        .detach(|| {
            let w = d::Wrinkles::new(
                &r,
                &[d::Wrinkle {
                    path,
                    waves,
                    radius,
                }],
            )?;
            w.apply(&mut p, &n)
        })
        .map_err(deform_error)?;
    Ok((vec3_array(py, &p, &[p.len()]), h[0]))
}
