//! `osteon.volumes` (bounding volumes per bone, ray picking, contacts) and the soft
//! tissue of `osteon.deform` (muscles, skin on springs): numpy in and out.

use crate::*;
use osteon::deform::{jiggle as jg, muscles as mu};
use osteon::volumes as vo;

/// Inverse bind matrices from a GltfSkin, a Skeleton (its rest pose) or a (J, 4, 4)
/// array.
fn inverse_bind_arg(obj: &Bound<'_, PyAny>) -> PyResult<Vec<Mat4>> {
    if let Ok(s) = obj.extract::<PyRef<'_, GltfSkin>>() {
        return Ok(s.inner.inverse_bind.clone());
    }
    if let Ok(s) = obj.extract::<PyRef<'_, Skeleton>>() {
        return Ok(osteon::skin::rest_inverse_bind(&s.inner));
    }
    palette_arg(obj).map_err(|_| {
        PyTypeError::new_err("expected a GltfSkin, a Skeleton or (J, 4, 4) inverse bind matrices")
    })
}

/// Palettes as a list of (J, 4, 4) or one (F, J, 4, 4) array.
fn palettes_arg(obj: &Bound<'_, PyAny>) -> PyResult<Vec<Vec<Mat4>>> {
    if let Ok((p, shape)) = float_array(obj, "palettes", "(F, J, 4, 4)", 4, &[4, 4]) {
        let j = shape[1];
        return Ok(mats_from(&p).chunks(j.max(1)).map(|c| c.to_vec()).collect());
    }
    obj.try_iter()?.map(|p| palette_arg(&p?)).collect()
}

/// What a batch of rays met: joints (-1 none) and distances.
type Hits<'py> = (Bound<'py, PyArray1<i64>>, Bound<'py, PyArray1<f32>>);

/// Bounding volumes per bone (capsules and oriented boxes in each joint's frame).
/// A capsule as a row: end a, end b, radius.
fn capsule_row(c: &osteon::volumes::Capsule) -> [f32; 7] {
    [c.a.x, c.a.y, c.a.z, c.b.x, c.b.y, c.b.z, c.radius]
}

/// `joints` rows of `N` values, NaN but where `rows` gives one (joint, values).
fn joint_rows<const N: usize>(
    joints: usize,
    rows: impl Iterator<Item = (usize, [f32; N])>,
) -> Vec<f32> {
    let mut flat = vec![f32::NAN; joints * N];
    for (k, r) in rows {
        flat[k * N..(k + 1) * N].copy_from_slice(&r);
    }
    flat
}

#[pyclass(module = "osteon.volumes", frozen)]
pub(crate) struct Volumes {
    inner: vo::BoneVolumes,
}

/// fit(mesh, weights, skin, palettes=None, threshold=0.5) -> Volumes: per joint a
/// capsule and a box holding every vertex it carries (its most influential joint, and
/// any joint whose weight reaches `threshold`), in the bind pose and in every palette
/// of `palettes` (a list of (J, 4, 4) or an (F, J, 4, 4) array: the frames of a clip
/// the volumes must hold). `skin` gives the inverse bind matrices: a GltfSkin, a
/// Skeleton (bound at rest) or a (J, 4, 4) array.
#[pyfunction]
#[pyo3(signature = (mesh, weights, skin, palettes=None, threshold=0.5))]
pub(crate) fn fit(
    py: Python<'_>,
    mesh: &Mesh,
    weights: &SkinWeights,
    skin: &Bound<'_, PyAny>,
    palettes: Option<&Bound<'_, PyAny>>,
    threshold: f32,
) -> PyResult<Volumes> {
    let ib = inverse_bind_arg(skin)?;
    let pals = palettes.map(palettes_arg).transpose()?.unwrap_or_default();
    let (m, w) = (mesh.inner.clone(), weights.inner.clone());
    let inner = py
        .detach(|| {
            let refs: Vec<&[Mat4]> = pals.iter().map(|p| p.as_slice()).collect();
            vo::fit(&m.positions, &w, &ib, &refs, vo::FitOptions { threshold })
        })
        .map_err(value_error)?;
    Ok(Volumes { inner })
}

#[pymethods]
impl Volumes {
    fn __repr__(&self) -> String {
        format!(
            "<osteon.volumes.Volumes {} joints, {} with volumes>",
            self.inner.volumes.len(),
            self.inner.joints().count()
        )
    }

    /// (J, 7): per joint its capsule in its own frame, end a (3), end b (3), radius;
    /// NaN for a joint without vertices.
    #[getter]
    fn capsules<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        let vols = &self.inner.volumes;
        let rows = vols.iter().enumerate();
        let rows = rows.filter_map(|(k, v)| Some((k, capsule_row(&v.as_ref()?.capsule))));
        shaped(py, joint_rows(vols.len(), rows), &[vols.len()], &[7])
    }

    /// (J, 15): per joint its box in its own frame: centre (3), axes as rows (9),
    /// half extents (3); NaN for a joint without vertices.
    #[getter]
    fn boxes<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        let vols = &self.inner.volumes;
        let rows = vols.iter().enumerate().filter_map(|(k, v)| {
            let b = v.as_ref()?.obb;
            let mut o = [0.0f32; 15];
            o[..3].copy_from_slice(&b.centre.to_array());
            for a in 0..3 {
                o[3 + 3 * a..6 + 3 * a].copy_from_slice(&b.axes.col(a).to_array());
            }
            o[12..].copy_from_slice(&b.half.to_array());
            Some((k, o))
        });
        shaped(py, joint_rows(vols.len(), rows), &[vols.len()], &[15])
    }

    /// (J,) float64: the convex hull volume of the points each joint's volumes were
    /// fitted to (0 for none): capsule or box volume over it is their tightness.
    #[getter]
    fn hull_volumes<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let v: Vec<f64> = self
            .inner
            .volumes
            .iter()
            .map(|v| v.as_ref().map_or(0.0, |v| v.hull_volume))
            .collect();
        v.into_pyarray(py)
    }

    /// Pairs of joints whose capsules touch in the bind pose (never contacts).
    #[getter]
    fn neighbours(&self) -> Vec<(usize, usize)> {
        self.inner.neighbours.clone()
    }

    /// posed_capsules(palette) -> (J, 7): the capsules where the palette puts them
    /// (NaN rows for joints without vertices).
    fn posed_capsules<'py>(
        &self,
        py: Python<'py>,
        palette: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let pal = palette_arg(palette)?;
        let posed = self.inner.posed_capsules(&pal).map_err(value_error)?;
        let j = self.inner.volumes.len();
        let rows = posed.into_iter().map(|(k, c)| (k, capsule_row(&c)));
        Ok(shaped(py, joint_rows(j, rows), &[j], &[7]))
    }

    /// raycast(palette, origins, directions, max_t=inf) -> (joints, t): for each ray
    /// (N, 3 origins and directions, normalised here) the joint whose posed capsule it
    /// meets first (int64, -1 for none) and the distance (float32, inf for none).
    #[pyo3(signature = (palette, origins, directions, max_t=f32::INFINITY))]
    fn raycast<'py>(
        &self,
        py: Python<'py>,
        palette: &Bound<'py, PyAny>,
        origins: &Bound<'py, PyAny>,
        directions: &Bound<'py, PyAny>,
        max_t: f32,
    ) -> PyResult<Hits<'py>> {
        let pal = palette_arg(palette)?;
        let (o, so) = float_array(origins, "origins", "(N, 3)", 2, &[3])?;
        let (d, sd) = float_array(directions, "directions", "(N, 3)", 2, &[3])?;
        if so != sd {
            return Err(PyValueError::new_err(format!(
                "origins {so:?} and directions {sd:?} differ in shape"
            )));
        }
        let mut tree = vo::CapsuleTree::default();
        self.inner.pose_into(&pal, &mut tree).map_err(value_error)?;
        let (joints, ts): (Vec<i64>, Vec<f32>) = py.detach(|| {
            o.chunks_exact(3)
                .zip(d.chunks_exact(3))
                .map(
                    |(o, d)| match tree.pick(Vec3::from_slice(o), Vec3::from_slice(d), max_t) {
                        Some(h) => (h.joint as i64, h.t),
                        None => (-1, f32::INFINITY),
                    },
                )
                .unzip()
        });
        Ok((joints.into_pyarray(py), ts.into_pyarray(py)))
    }

    /// contacts(palette) -> list of (joint a, joint b, depth): body parts whose
    /// capsules overlap in this pose, leaving out the bind pose's neighbours.
    fn contacts(&self, palette: &Bound<'_, PyAny>) -> PyResult<Vec<(usize, usize, f32)>> {
        let pal = palette_arg(palette)?;
        Ok(self
            .inner
            .contacts(&pal)
            .map_err(value_error)?
            .into_iter()
            .map(|c| (c.a, c.b, c.depth))
            .collect())
    }

    /// below_floor(palette, floor=(0, 0, 0), up=(0, 1, 0)) -> list of (joint, depth):
    /// joints whose volumes reach below the floor plane, deepest first.
    #[pyo3(signature = (palette, floor=None, up=None))]
    fn below_floor(
        &self,
        palette: &Bound<'_, PyAny>,
        floor: Option<&Bound<'_, PyAny>>,
        up: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Vec<(usize, f32)>> {
        let pal = palette_arg(palette)?;
        let floor = floor
            .map(|f| crate::deform::vec3_arg(f, "floor"))
            .transpose()?
            .unwrap_or(Vec3::ZERO);
        let up = up
            .map(|f| crate::deform::vec3_arg(f, "up"))
            .transpose()?
            .unwrap_or(Vec3::Y);
        self.inner.below_floor(&pal, floor, up).map_err(value_error)
    }
}

/// Skin on springs: Jiggle(strength, frequency=3.0, damping=0.25), strength (V,) in
/// [0, 1]; `step(skinned, dt)` returns the shown positions (V, 3).
#[pyclass(module = "osteon.deform")]
pub(crate) struct Jiggle {
    inner: jg::Jiggle,
}

#[pymethods]
impl Jiggle {
    #[new]
    #[pyo3(signature = (strength, frequency=3.0, damping=0.25))]
    fn new(strength: &Bound<'_, PyAny>, frequency: f32, damping: f32) -> PyResult<Jiggle> {
        let (s, _) = float_array(strength, "strength", "(V,)", 1, &[])?;
        let inner =
            jg::Jiggle::new(s, jg::JiggleOptions { frequency, damping }).map_err(value_error)?;
        Ok(Jiggle { inner })
    }

    /// step(skinned, dt) -> (V, 3): the springs advanced by `dt` seconds toward the
    /// skinned positions (V, 3). The first step starts at rest.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        skinned: &Bound<'py, PyAny>,
        dt: f32,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (p, _) = float_array(skinned, "skinned", "(V, 3)", 2, &[3])?;
        let target = vec3s_from(&p, "skinned")?;
        let mut out = vec![Vec3::ZERO; target.len()];
        self.inner
            .step(&target, dt, &mut out)
            .map_err(value_error)?;
        Ok(vec3_array(py, &out, &[out.len()]))
    }

    /// Forgets the motion: the next step starts at rest.
    fn reset(&mut self) {
        self.inner.reset();
    }
}

/// jiggle_strength(weights, joints) -> (V,): a strength map from `joints` (a dict of
/// joint index to strength): each vertex's skin weights times its joints' strengths.
#[pyfunction]
pub(crate) fn jiggle_strength<'py>(
    py: Python<'py>,
    weights: &SkinWeights,
    joints: std::collections::HashMap<usize, f32>,
) -> Bound<'py, PyArray1<f32>> {
    let pairs: Vec<(usize, f32)> = joints.into_iter().collect();
    jg::strength_from_joints(&weights.inner, &pairs).into_pyarray(py)
}

/// Muscles bound to a mesh: Muscles.humanoid(skeleton, mesh, weights, skin=None,
/// front=(0, 0, 1)) or Muscles.from_json(text, skeleton, mesh); `apply(palette,
/// positions, normals)` lifts skinned skin where they swell.
#[pyclass(module = "osteon.deform", frozen)]
pub(crate) struct Muscles {
    inner: mu::Muscles,
    skeleton: Arc<osteon::Skeleton>,
}

#[pymethods]
impl Muscles {
    /// The humanoid muscles (biceps, triceps, forearm, deltoid, pectoral, glute,
    /// quadriceps, hamstrings, calf a side) placed by joint names and sized from
    /// the mesh; `skin` (a GltfSkin or (J, 4, 4) inverse binds) gives the bind pose,
    /// else the skeleton's rest.
    #[staticmethod]
    #[pyo3(signature = (skeleton, mesh, weights, skin=None, front=None))]
    fn humanoid(
        skeleton: &Skeleton,
        mesh: &Mesh,
        weights: &SkinWeights,
        skin: Option<&Bound<'_, PyAny>>,
        front: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Muscles> {
        let ib = match skin {
            Some(s) => inverse_bind_arg(s)?,
            None => osteon::skin::rest_inverse_bind(&skeleton.inner),
        };
        let front = front
            .map(|f| crate::deform::vec3_arg(f, "front"))
            .transpose()?
            .unwrap_or(Vec3::Z);
        let joints = osteon::rig::bind_positions(&ib);
        let placed =
            mu::humanoid_muscles(&skeleton.inner, &joints, &mesh.inner, &weights.inner, front)
                .map_err(value_error)?;
        let inner = mu::Muscles::new(placed, &mesh.inner.positions, skeleton.inner.len())
            .map_err(value_error)?;
        Ok(Muscles {
            inner,
            skeleton: skeleton.inner.clone(),
        })
    }

    /// Muscles read from the JSON of `to_json` (joints by name, points at rest).
    #[staticmethod]
    fn from_json(text: &str, skeleton: &Skeleton, mesh: &Mesh) -> PyResult<Muscles> {
        let list = mu::Muscles::from_json(text, &skeleton.inner).map_err(value_error)?;
        let inner = mu::Muscles::new(list, &mesh.inner.positions, skeleton.inner.len())
            .map_err(value_error)?;
        Ok(Muscles {
            inner,
            skeleton: skeleton.inner.clone(),
        })
    }

    fn to_json(&self) -> String {
        serde_json::to_string_pretty(&self.inner.to_json(&self.skeleton)).expect("JSON")
    }

    #[getter]
    fn names(&self) -> Vec<String> {
        self.inner.muscles.iter().map(|m| m.name.clone()).collect()
    }

    /// (M,) float64: each muscle's volume, π R² L k, the same in every pose.
    #[getter]
    fn volumes<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let v: Vec<f64> = self.inner.muscles.iter().map(|m| m.rest_volume()).collect();
        v.into_pyarray(py)
    }

    /// posed(palette) -> (M, 7): each muscle's origin (3), insertion (3) and belly
    /// radius in the pose of `palette`.
    fn posed<'py>(
        &self,
        py: Python<'py>,
        palette: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let pal = palette_arg(palette)?;
        check_palette(&pal, self.skeleton.len())?;
        let flat: Vec<f32> = self
            .inner
            .muscles
            .iter()
            .flat_map(|m| {
                let p = m.posed(&pal);
                [
                    p.origin.x,
                    p.origin.y,
                    p.origin.z,
                    p.insertion.x,
                    p.insertion.y,
                    p.insertion.z,
                    p.radius,
                ]
            })
            .collect();
        Ok(shaped(py, flat, &[self.inner.muscles.len()], &[7]))
    }

    /// surface(i, palette, rings=48, sides=32) -> Mesh: muscle i's surface in the pose.
    #[pyo3(signature = (i, palette, rings=48, sides=32))]
    fn surface(
        &self,
        i: usize,
        palette: &Bound<'_, PyAny>,
        rings: usize,
        sides: usize,
    ) -> PyResult<Mesh> {
        let pal = palette_arg(palette)?;
        check_palette(&pal, self.skeleton.len())?;
        let m = self.inner.muscles.get(i).ok_or_else(|| {
            PyIndexError::new_err(format!("muscle {i} of {}", self.inner.muscles.len()))
        })?;
        if rings < 2 || sides < 3 {
            return Err(PyValueError::new_err("rings >= 2 and sides >= 3"));
        }
        Ok(Mesh {
            inner: Arc::new(m.surface(&pal, rings, sides)),
        })
    }

    /// apply(palette, positions, normals) -> (V, 3): skinned positions lifted along
    /// their skinned normals where the muscles of this pose swell.
    fn apply<'py>(
        &self,
        py: Python<'py>,
        palette: &Bound<'py, PyAny>,
        positions: &Bound<'py, PyAny>,
        normals: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let pal = palette_arg(palette)?;
        let (p, _) = float_array(positions, "positions", "(V, 3)", 2, &[3])?;
        let (n, _) = float_array(normals, "normals", "(V, 3)", 2, &[3])?;
        let mut p = vec3s_from(&p, "positions")?;
        let n = vec3s_from(&n, "normals")?;
        self.inner.apply(&pal, &mut p, &n).map_err(value_error)?;
        Ok(vec3_array(py, &p, &[p.len()]))
    }
}

fn check_palette(pal: &[Mat4], joints: usize) -> PyResult<()> {
    if pal.len() == joints {
        Ok(())
    } else {
        Err(PyValueError::new_err(format!(
            "the palette has {} matrices, the skeleton {joints} joints",
            pal.len()
        )))
    }
}
