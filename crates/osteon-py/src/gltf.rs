//! glTF and meshes: files read and written, meshes, skin weights, skins.

use crate::*;

/// A triangle mesh: positions (V, 3), normals (V, 3), uvs (V, 2) or None, faces
/// (T, 3) uint32. Arrays are copies.
#[pyclass(module = "osteon", frozen)]
pub(crate) struct Mesh {
    pub(crate) inner: Arc<osteon::Mesh>,
}

#[pymethods]
impl Mesh {
    /// Mesh(positions, faces, normals=None): normals are computed (area-weighted) when
    /// not given.
    #[new]
    #[pyo3(signature = (positions, faces, normals=None))]
    fn new(
        positions: &Bound<'_, PyAny>,
        faces: &Bound<'_, PyAny>,
        normals: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Mesh> {
        let (p, _) = float_array(positions, "positions", "(V, 3)", 2, &[3])?;
        let faces: PyReadonlyArrayDyn<'_, i64> = faces
            .call_method1("astype", ("int64",))?
            .extract()
            .map_err(|_| PyTypeError::new_err("faces must be an integer array of shape (T, 3)"))?;
        if faces.shape().len() != 2 || faces.shape()[1] != 3 {
            return Err(PyValueError::new_err(format!(
                "faces must have shape (T, 3), got {:?}",
                faces.shape()
            )));
        }
        let idx: Vec<u32> = faces
            .as_array()
            .iter()
            .map(|&i| {
                u32::try_from(i).map_err(|_| {
                    PyValueError::new_err(format!("faces holds {i}, not a vertex index"))
                })
            })
            .collect::<PyResult<_>>()?;
        let mut m = osteon::Mesh::new(
            p.chunks_exact(3)
                .map(|c| Vec3::new(c[0], c[1], c[2]))
                .collect(),
            idx,
        )
        .map_err(value_error)?;
        match normals {
            Some(n) => {
                let (n, _) =
                    float_array(n, "normals", &format!("({}, 3)", m.num_vertices()), 2, &[3])?;
                m.normals = n
                    .chunks_exact(3)
                    .map(|c| Vec3::new(c[0], c[1], c[2]))
                    .collect();
                m.validate().map_err(value_error)?;
            }
            None => m.compute_normals(),
        }
        Ok(Mesh { inner: Arc::new(m) })
    }

    fn __repr__(&self) -> String {
        format!(
            "<osteon.Mesh {} vertices, {} triangles>",
            self.inner.num_vertices(),
            self.inner.num_triangles()
        )
    }

    #[getter]
    fn positions<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        vec3_array(py, &self.inner.positions, &[self.inner.num_vertices()])
    }

    #[getter]
    fn normals<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        vec3_array(py, &self.inner.normals, &[self.inner.normals.len()])
    }

    #[getter]
    fn uvs<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray2<f32>>> {
        if self.inner.uvs.is_empty() {
            return None;
        }
        let flat: Vec<f32> = self.inner.uvs.iter().flat_map(|t| t.to_array()).collect();
        Some(
            Array2::from_shape_vec((self.inner.uvs.len(), 2), flat)
                .expect("sizes")
                .into_pyarray(py),
        )
    }

    /// Triangles, (T, 3) uint32 vertex indices.
    #[getter]
    fn faces<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<u32>> {
        Array2::from_shape_vec((self.inner.num_triangles(), 3), self.inner.indices.clone())
            .expect("sizes")
            .into_pyarray(py)
    }

    fn write_obj(&self, py: Python<'_>, path: std::path::PathBuf) -> PyResult<()> {
        let m = self.inner.clone();
        py.detach(|| osteon::io::obj::write_obj(&path, &m))
            .map_err(|e| io_error(py, e))
    }
}

/// Skin weights: K influences per vertex, sorted by weight, summing to 1.
#[pyclass(module = "osteon", frozen)]
pub(crate) struct SkinWeights {
    pub(crate) inner: Arc<osteon::skin::SkinWeights>,
}

#[pymethods]
impl SkinWeights {
    /// SkinWeights(joints, weights): (V, K) joint indices and (V, K) weights; the K
    /// largest of each row are kept, sorted, renormalised.
    #[new]
    fn new(joints: &Bound<'_, PyAny>, weights: &Bound<'_, PyAny>) -> PyResult<SkinWeights> {
        let (w, shape) = float_array(weights, "weights", "(V, K)", 2, &[])?;
        let j: PyReadonlyArrayDyn<'_, i64> = joints
            .call_method1("astype", ("int64",))?
            .extract()
            .map_err(|_| {
            PyTypeError::new_err("joints must be an integer array of shape (V, K)")
        })?;
        if j.shape() != shape.as_slice() {
            return Err(PyValueError::new_err(format!(
                "joints has shape {:?}, weights {:?}",
                j.shape(),
                shape
            )));
        }
        let k = shape[1];
        let jv: Vec<i64> = j.as_array().iter().copied().collect();
        let max = jv.iter().copied().max().unwrap_or(0).max(0) as usize + 1;
        let rows = jv
            .chunks_exact(k.max(1))
            .zip(w.chunks_exact(k.max(1)))
            .map(|(js, ws)| {
                js.iter()
                    .zip(ws)
                    .filter(|(_, &w)| w != 0.0)
                    .map(|(&j, &w)| (j.max(0) as u32, w))
                    .collect()
            });
        if jv.iter().any(|&j| j < 0) {
            return Err(PyValueError::new_err("joints holds a negative index"));
        }
        let inner = osteon::skin::SkinWeights::from_influences(k.clamp(1, 8), max, rows)
            .map_err(value_error)?;
        Ok(SkinWeights {
            inner: Arc::new(inner),
        })
    }

    fn __repr__(&self) -> String {
        format!(
            "<osteon.SkinWeights {} vertices, {} influences>",
            self.inner.num_vertices(),
            self.inner.k()
        )
    }

    /// (V, K) joint indices, int32.
    #[getter]
    fn joints<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<i32>> {
        let v: Vec<i32> = self.inner.joints().iter().map(|&j| j as i32).collect();
        Array2::from_shape_vec((self.inner.num_vertices(), self.inner.k()), v)
            .expect("sizes")
            .into_pyarray(py)
    }

    /// (V, K) weights, float32.
    #[getter]
    fn weights<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f32>> {
        Array2::from_shape_vec(
            (self.inner.num_vertices(), self.inner.k()),
            self.inner.weights().to_vec(),
        )
        .expect("sizes")
        .into_pyarray(py)
    }
}

/// A glTF skin: its skeleton, inverse bind matrices, root transform and clips.
#[pyclass(module = "osteon", frozen)]
pub(crate) struct GltfSkin {
    pub(crate) inner: Arc<osteon::io::gltf::Skin>,
}

#[pymethods]
impl GltfSkin {
    fn __repr__(&self) -> String {
        format!(
            "<osteon.GltfSkin '{}' {} joints, {} clips>",
            self.inner.name,
            self.inner.skeleton.len(),
            self.inner.animations.len()
        )
    }

    #[getter]
    fn name(&self) -> String {
        self.inner.name.clone()
    }

    #[getter]
    fn skeleton(&self) -> Skeleton {
        Skeleton {
            inner: Arc::new(self.inner.skeleton.clone()),
        }
    }

    /// (J, 4, 4) inverse bind matrices, skeleton order.
    #[getter]
    fn inverse_bind<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        mat_array(
            py,
            &self.inner.inverse_bind,
            &[self.inner.inverse_bind.len()],
        )
    }

    /// (4, 4) transform of the nodes above the skeleton.
    #[getter]
    fn root_transform<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        mat_array(py, &[self.inner.root_transform], &[1]).get_item(0)
    }

    /// The clips, by name.
    #[getter]
    fn clips(&self) -> Vec<(String, Clip)> {
        self.inner
            .animations
            .iter()
            .map(|a| (a.name.clone(), Clip::wrap(a.clip.clone(), Vec::new())))
            .collect()
    }

    /// One clip, by name or index.
    fn clip(&self, key: &Bound<'_, PyAny>) -> PyResult<Clip> {
        let k = key.str()?.to_string();
        let a = self
            .inner
            .animation(&k)
            .ok_or_else(|| PyIndexError::new_err(format!("no clip {k:?}")))?;
        Ok(Clip::wrap(a.clip.clone(), Vec::new()))
    }

    /// The skinning palette (J, 4, 4) of a pose of this skin: root @ world_j @ inverse_bind_j.
    fn palette<'py>(&self, py: Python<'py>, pose: &Pose) -> PyResult<Bound<'py, PyAny>> {
        let m = pose.model()?;
        let mut out = vec![Mat4::IDENTITY; m.len()];
        osteon::skin::palette(
            &self.inner.root_transform,
            &m,
            &self.inner.inverse_bind,
            &mut out,
        )
        .map_err(value_error)?;
        Ok(mat_array(py, &out, &[out.len()]))
    }
}

/// A glTF mesh as Python sees it: (name, mesh, skin index or None, weights or None).
pub(crate) type MeshEntry = (String, Py<Mesh>, Option<usize>, Option<Py<SkinWeights>>);

/// What a glTF file holds: skins and meshes.
#[pyclass(module = "osteon", frozen)]
pub(crate) struct Gltf {
    pub(crate) skins: Vec<Py<GltfSkin>>,
    pub(crate) meshes: Vec<MeshEntry>,
    /// Each mesh's morph targets and default weights.
    pub(crate) morphs: Vec<(Vec<osteon::io::gltf::MorphTarget>, Vec<f32>)>,
    pub(crate) warnings: Vec<String>,
    /// The whole file as read: what scene_mesh and the weights' sampling work on.
    pub(crate) file: Arc<osteon::io::gltf::Gltf>,
}

#[pymethods]
impl Gltf {
    fn __repr__(&self) -> String {
        format!(
            "<osteon.Gltf {} skins, {} meshes>",
            self.skins.len(),
            self.meshes.len()
        )
    }

    #[getter]
    fn skins(&self, py: Python<'_>) -> Vec<Py<GltfSkin>> {
        self.skins.iter().map(|s| s.clone_ref(py)).collect()
    }

    /// The meshes as (name, mesh, skin index or None, weights or None).
    #[getter]
    #[allow(clippy::type_complexity)]
    fn meshes(
        &self,
        py: Python<'_>,
    ) -> Vec<(String, Py<Mesh>, Option<usize>, Option<Py<SkinWeights>>)> {
        self.meshes
            .iter()
            .map(|(n, m, s, w)| {
                (
                    n.clone(),
                    m.clone_ref(py),
                    *s,
                    w.as_ref().map(|w| w.clone_ref(py)),
                )
            })
            .collect()
    }

    /// morph_targets(mesh=0) -> (positions (T, V, 3), normals (T, V, 3) or None): the
    /// mesh's morph target deltas (T = 0 without targets).
    #[pyo3(signature = (mesh=0))]
    fn morph_targets<'py>(
        &self,
        py: Python<'py>,
        mesh: usize,
    ) -> PyResult<(Bound<'py, PyAny>, Option<Bound<'py, PyAny>>)> {
        let (targets, _) = self.morphs.get(mesh).ok_or_else(|| {
            PyIndexError::new_err(format!("mesh {mesh} of {}", self.morphs.len()))
        })?;
        let v = self.meshes[mesh].1.get().inner.num_vertices();
        let pos: Vec<Vec3> = targets
            .iter()
            .flat_map(|t| t.positions.iter().copied())
            .collect();
        let normals = targets.iter().all(|t| t.normals.len() == v) && !targets.is_empty();
        let nrm = normals.then(|| {
            let n: Vec<Vec3> = targets
                .iter()
                .flat_map(|t| t.normals.iter().copied())
                .collect();
            vec3_array(py, &n, &[targets.len(), v])
        });
        Ok((vec3_array(py, &pos, &[targets.len(), v]), nrm))
    }

    /// morph_weights(mesh=0, animation=None, time=0.0) -> (T,): the mesh's morph
    /// weights at `time` (seconds) of `animation` (its weights track sampled as glTF
    /// interpolates it), or its default weights (zeros where the file gives none).
    #[pyo3(signature = (mesh=0, animation=None, time=0.0))]
    fn morph_weights<'py>(
        &self,
        py: Python<'py>,
        mesh: usize,
        animation: Option<&str>,
        time: f64,
    ) -> PyResult<Bound<'py, PyAny>> {
        if mesh >= self.morphs.len() {
            return Err(PyIndexError::new_err(format!(
                "mesh {mesh} of {}",
                self.morphs.len()
            )));
        }
        if !time.is_finite() {
            return Err(PyValueError::new_err("time must be finite"));
        }
        let w = osteon::deform::morph::weights_at(&self.file, mesh, animation, time);
        let n = w.len();
        Ok(shaped(py, w, &[n], &[]))
    }

    /// scene_mesh(animation=None, time=0.0, method="lbs") -> Mesh: every mesh of the
    /// scene at `time` of `animation` in world space, as `osteon skin` writes it (each
    /// morphed, then skinned, or placed under its joint or at its node); without an
    /// animation, the rest pose.
    #[pyo3(signature = (animation=None, time=0.0, method="lbs"))]
    fn scene_mesh(
        &self,
        py: Python<'_>,
        animation: Option<&str>,
        time: f64,
        method: &str,
    ) -> PyResult<Mesh> {
        let method = osteon::skin::Method::from_name(method).map_err(PyValueError::new_err)?;
        if !time.is_finite() {
            return Err(PyValueError::new_err("time must be finite"));
        }
        let g = self.file.clone();
        let m = py
            .detach(|| osteon::deform::scene::scene_mesh(&g, animation, time, method))
            .map_err(value_error)?;
        Ok(Mesh { inner: Arc::new(m) })
    }

    /// The first mesh (the character, for most files).
    #[getter]
    fn mesh(&self, py: Python<'_>) -> Option<Py<Mesh>> {
        self.meshes.first().map(|m| m.1.clone_ref(py))
    }

    /// The weights of the first skinned mesh.
    #[getter]
    fn weights(&self, py: Python<'_>) -> Option<Py<SkinWeights>> {
        self.meshes
            .iter()
            .find_map(|m| m.3.as_ref().map(|w| w.clone_ref(py)))
    }

    /// The skin of the first skinned mesh (or the first skin).
    #[getter]
    fn skin(&self, py: Python<'_>) -> Option<Py<GltfSkin>> {
        let i = self.meshes.iter().find_map(|m| m.2).unwrap_or(0);
        self.skins.get(i).map(|s| s.clone_ref(py))
    }

    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.warnings.clone()
    }
}

/// read_gltf(path) -> Gltf: a .gltf or .glb file's skins, meshes and clips.
#[pyfunction]
pub(crate) fn read_gltf(py: Python<'_>, path: std::path::PathBuf) -> PyResult<Gltf> {
    let g = py
        .detach(|| osteon::io::gltf::read_gltf(&path))
        .map_err(|e| io_error(py, e))?;
    let file = Arc::new(g.clone());
    let skins = g
        .skins
        .into_iter()
        .map(|s| Py::new(py, GltfSkin { inner: Arc::new(s) }))
        .collect::<PyResult<_>>()?;
    let morphs = g
        .meshes
        .iter()
        .map(|m| (m.morph_targets.clone(), m.morph_weights.clone()))
        .collect();
    let meshes = g
        .meshes
        .into_iter()
        .map(|m| {
            let w = m
                .weights
                .map(|w| Py::new(py, SkinWeights { inner: Arc::new(w) }))
                .transpose()?;
            Ok((
                m.name,
                Py::new(
                    py,
                    Mesh {
                        inner: Arc::new(m.mesh),
                    },
                )?,
                m.skin,
                w,
            ))
        })
        .collect::<PyResult<_>>()?;
    Ok(Gltf {
        skins,
        meshes,
        morphs,
        warnings: g.warnings,
        file,
    })
}

/// read_obj(path) -> Mesh
#[pyfunction]
pub(crate) fn read_obj(py: Python<'_>, path: std::path::PathBuf) -> PyResult<Mesh> {
    let m = py
        .detach(|| osteon::io::obj::read_obj(&path))
        .map_err(|e| io_error(py, e))?;
    Ok(Mesh { inner: Arc::new(m) })
}

/// write_gltf(path, skeleton, clips=None, mesh=None, weights=None, inverse_bind=None)
///
/// Writes `.glb` (one binary file) or `.gltf` (JSON, buffer embedded): the skeleton as
/// a node tree, `clips` as animations (a Clip, a list of Clips or of (name, Clip), or a
/// dict name -> Clip; each of this skeleton), and with `mesh` and `weights` a mesh
/// skinned to it, bound at the rest pose unless `inverse_bind` (J, 4, 4) is given.
/// What Blender, three.js and game engines import.
#[pyfunction]
#[pyo3(signature = (path, skeleton, clips=None, mesh=None, weights=None, inverse_bind=None))]
pub(crate) fn write_gltf(
    py: Python<'_>,
    path: std::path::PathBuf,
    skeleton: &Skeleton,
    clips: Option<&Bound<'_, PyAny>>,
    mesh: Option<&Mesh>,
    weights: Option<&SkinWeights>,
    inverse_bind: Option<&Bound<'_, PyAny>>,
) -> PyResult<()> {
    let mut named: Vec<(String, Arc<osteon::Clip>)> = Vec::new();
    if let Some(c) = clips {
        let entries: Vec<Bound<'_, PyAny>> = if let Ok(d) = c.cast::<pyo3::types::PyDict>() {
            d.items().iter().collect()
        } else if c.extract::<PyRef<'_, Clip>>().is_ok() {
            vec![c.clone()]
        } else {
            c.try_iter()?.collect::<PyResult<_>>()?
        };
        for (k, e) in entries.iter().enumerate() {
            let (name, clip) = match e.extract::<PyRef<'_, Clip>>() {
                Ok(clip) => (format!("clip{k}"), clip.inner.clone()),
                Err(_) => {
                    let (n, clip): (String, PyRef<'_, Clip>) = e.extract().map_err(|_| {
                        PyTypeError::new_err(
                            "clips must be a Clip, a list of Clips or (name, Clip) pairs, or a dict name -> Clip",
                        )
                    })?;
                    (n, clip.inner.clone())
                }
            };
            named.push((name, clip));
        }
    }
    let ibm = inverse_bind.map(palette_arg).transpose()?;
    let rigged = match (mesh, weights) {
        (Some(m), Some(w)) => Some((m.inner.clone(), w.inner.clone())),
        (None, None) => None,
        _ => {
            return Err(PyValueError::new_err(
                "mesh and weights go together: give both or neither",
            ))
        }
    };
    let sk = skeleton.inner.clone();
    py.detach(|| {
        let refs: Vec<(&str, &osteon::Clip)> = named
            .iter()
            .map(|(n, c)| (n.as_str(), c.as_ref()))
            .collect();
        let out = osteon::io::gltf::GltfOutput {
            mesh: rigged.as_ref().map(|(m, w)| (m.as_ref(), w.as_ref())),
            inverse_bind: ibm.as_deref(),
            ..osteon::io::gltf::GltfOutput::skeleton(&sk, &refs)
        };
        osteon::io::gltf::write_gltf(&path, &out)
    })
    .map_err(|e| io_error(py, e))
}
