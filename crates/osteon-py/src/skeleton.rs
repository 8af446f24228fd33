//! Skeletons and poses (osteon::Skeleton, osteon::Pose).

use crate::*;

/// A skeleton: joints in depth-first order, each parent before its children; end
/// sites are leaf joints flagged in `end_sites`.
#[pyclass(module = "osteon", frozen)]
pub(crate) struct Skeleton {
    pub(crate) inner: Arc<osteon::Skeleton>,
}

#[pymethods]
impl Skeleton {
    /// The rest (bind) pose: every joint at its rest transform.
    fn rest_pose(&self) -> Pose {
        Pose {
            skeleton: self.inner.clone(),
            pose: osteon::Pose::rest(&self.inner),
        }
    }

    /// (J, 4, 4) inverse bind matrices of the rest pose: the inverse of each joint's
    /// model-space matrix at rest (what a skeleton without a glTF skin is bound by).
    fn inverse_bind<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        let m = osteon::skin::rest_inverse_bind(&self.inner);
        mat_array(py, &m, &[m.len()])
    }

    /// palette(pose, inverse_bind=None) -> (J, 4, 4): the skinning palette of `pose`,
    /// model_j @ inverse_bind_j, bound at the rest pose unless `inverse_bind` (J, 4, 4)
    /// is given. The rest pose gives identities; feed it to osteon.skin.lbs or dqs.
    #[pyo3(signature = (pose, inverse_bind=None))]
    fn palette<'py>(
        &self,
        py: Python<'py>,
        pose: &Pose,
        inverse_bind: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        if !pose.skeleton.same_hierarchy(&self.inner) {
            return Err(PyValueError::new_err(
                "the pose belongs to a skeleton with other joints",
            ));
        }
        let ibm = match inverse_bind {
            Some(b) => palette_arg(b)?,
            None => osteon::skin::rest_inverse_bind(&self.inner),
        };
        let m = pose.model()?;
        let mut out = vec![Mat4::IDENTITY; m.len()];
        osteon::skin::palette(&Mat4::IDENTITY, &m, &ibm, &mut out).map_err(value_error)?;
        Ok(mat_array(py, &out, &[out.len()]))
    }

    /// Skeleton(names, parents, offsets, channels=None, end_sites=None)
    ///
    /// names: list of unique str; parents: ints, -1 for a root, each parent before its
    /// child; offsets: (J, 3) rest translations relative to the parent; channels: per
    /// joint a BVH channel list such as "Zrotation Xrotation Yrotation" (default: roots
    /// "Xposition Yposition Zposition Zrotation Xrotation Yrotation", other joints
    /// "Zrotation Xrotation Yrotation", end sites none); end_sites: per joint bool.
    #[new]
    #[pyo3(signature = (names, parents, offsets, channels=None, end_sites=None))]
    fn new(
        names: Vec<String>,
        parents: Vec<i64>,
        offsets: &Bound<'_, PyAny>,
        channels: Option<Vec<String>>,
        end_sites: Option<Vec<bool>>,
    ) -> PyResult<Self> {
        let n = names.len();
        let (off, _) = float_array(offsets, "offsets", &format!("({n}, 3)"), 2, &[3])?;
        let count = |what: &str, len: usize| {
            if len == n {
                Ok(())
            } else {
                Err(PyValueError::new_err(format!(
                    "{what} has {len} entries, names has {n}"
                )))
            }
        };
        count("parents", parents.len())?;
        count("offsets", off.len() / 3)?;
        let ends = end_sites.unwrap_or_else(|| vec![false; n]);
        count("end_sites", ends.len())?;
        if let Some(c) = &channels {
            count("channels", c.len())?;
        }
        let mut joints = Vec::with_capacity(n);
        for i in 0..n {
            let parent = match parents[i] {
                p if p < 0 => None,
                p => Some(p as usize),
            };
            let offset = Vec3::new(off[3 * i], off[3 * i + 1], off[3 * i + 2]);
            if ends[i] {
                let p = parent
                    .ok_or_else(|| PyValueError::new_err(format!("end site {i} has no parent")))?;
                joints.push(JointDef::end_site(names[i].clone(), p, offset));
                continue;
            }
            let layout = match &channels {
                Some(c) => parse_layout(&c[i])
                    .map_err(|m| PyValueError::new_err(format!("channels[{i}]: {m}")))?,
                None if parent.is_none() => {
                    ChannelLayout::root([osteon::Axis::Z, osteon::Axis::X, osteon::Axis::Y])
                }
                None => {
                    ChannelLayout::rotation(&[osteon::Axis::Z, osteon::Axis::X, osteon::Axis::Y])
                }
            };
            joints.push(JointDef::new(names[i].clone(), parent, offset).with_channels(layout));
        }
        let inner = osteon::Skeleton::new(joints).map_err(value_error)?;
        Ok(Skeleton {
            inner: Arc::new(inner),
        })
    }

    fn __len__(&self) -> usize {
        self.inner.len()
    }

    fn __repr__(&self) -> String {
        let roots: Vec<&str> = self.inner.roots().map(|r| self.inner.name(r)).collect();
        format!(
            "<osteon.Skeleton {} joints, roots {:?}>",
            self.inner.len(),
            roots
        )
    }

    /// Joint names, in skeleton order.
    #[getter]
    fn names(&self) -> Vec<String> {
        self.inner.names().to_vec()
    }

    /// Parent index of each joint, -1 for roots: int32 array (J,).
    #[getter]
    fn parents<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i32>> {
        Array1::from_vec(self.inner.parents().to_vec()).into_pyarray(py)
    }

    /// Rest translations relative to the parent (the BVH OFFSETs): (J, 3).
    #[getter]
    fn offsets<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        let v: Vec<Vec3> = (0..self.inner.len())
            .map(|j| self.inner.offset(j))
            .collect();
        vec3_array(py, &v, &[v.len()])
    }

    /// Whether each joint is an end site: list of bool.
    #[getter]
    fn end_sites(&self) -> Vec<bool> {
        (0..self.inner.len())
            .map(|j| self.inner.is_end_site(j))
            .collect()
    }

    /// Each joint's channels as the BVH CHANNELS line lists them.
    #[getter]
    fn channels(&self) -> Vec<Vec<String>> {
        (0..self.inner.len())
            .map(|j| {
                self.inner
                    .channels(j)
                    .channels()
                    .map(|c| c.name().to_string())
                    .collect()
            })
            .collect()
    }

    /// Index of the joint with this name, or None.
    fn find(&self, name: &str) -> Option<usize> {
        self.inner.find(name)
    }

    fn children(&self, joint: usize) -> PyResult<Vec<usize>> {
        self.check(joint)?;
        Ok(self.inner.children(joint).collect())
    }

    /// Number of ancestors (0 for a root).
    fn depth(&self, joint: usize) -> PyResult<usize> {
        self.check(joint)?;
        Ok(self.inner.depth(joint))
    }

    /// Joints from `a` to `b` through their lowest common ancestor, or None when they
    /// lie in different trees.
    fn chain(&self, a: usize, b: usize) -> PyResult<Option<Vec<usize>>> {
        self.check(a)?;
        self.check(b)?;
        Ok(self.inner.chain(a, b))
    }

    /// Degrees of freedom of a joint: (rotation, translation), from its channels.
    fn dof(&self, joint: usize) -> PyResult<(usize, usize)> {
        self.check(joint)?;
        Ok(self.inner.dof(joint))
    }

    /// Bones as (parent, child) index pairs.
    #[getter]
    fn bones(&self) -> Vec<(usize, usize)> {
        self.inner.bones().collect()
    }
}

pub(crate) fn parse_layout(s: &str) -> Result<ChannelLayout, String> {
    let mut v = Vec::new();
    for w in s.split_whitespace() {
        v.push(Channel::parse(w.as_bytes()).ok_or_else(|| format!("unknown channel {w:?}"))?);
    }
    ChannelLayout::new(&v).map_err(|c| format!("channel {} listed twice", c.name()))
}

impl Skeleton {
    pub(crate) fn check(&self, joint: usize) -> PyResult<()> {
        if joint < self.inner.len() {
            Ok(())
        } else {
            Err(PyIndexError::new_err(format!(
                "joint {joint} does not exist: the skeleton has {} joints",
                self.inner.len()
            )))
        }
    }
}

/// One pose of a skeleton: local rotations (J, 4) as quaternions (x, y, z, w) and
/// translations (J, 3) relative to each parent.
#[pyclass(module = "osteon", frozen)]
pub(crate) struct Pose {
    pub(crate) skeleton: Arc<osteon::Skeleton>,
    pub(crate) pose: osteon::Pose,
}

#[pymethods]
impl Pose {
    /// Pose(skeleton, rotations=None, translations=None)
    ///
    /// rotations: (J, 4) local quaternions (x, y, z, w), normalised here; translations:
    /// (J, 3) relative to each parent. Each left out is the skeleton's rest value, so
    /// Pose(skeleton) is the rest pose.
    #[new]
    #[pyo3(signature = (skeleton, rotations=None, translations=None))]
    fn new(
        skeleton: &Skeleton,
        rotations: Option<&Bound<'_, PyAny>>,
        translations: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Pose> {
        let sk = skeleton.inner.clone();
        let j = sk.len();
        let mut pose = osteon::Pose::rest(&sk);
        if let Some(r) = rotations {
            let (v, _) = float_array(r, "rotations", &format!("({j}, 4)"), 2, &[4])?;
            if v.len() != 4 * j {
                return Err(PyValueError::new_err(format!(
                    "rotations must have shape ({j}, 4)"
                )));
            }
            pose.rotations = quats_from(&v, "rotations")?;
        }
        if let Some(t) = translations {
            let (v, _) = float_array(t, "translations", &format!("({j}, 3)"), 2, &[3])?;
            if v.len() != 3 * j {
                return Err(PyValueError::new_err(format!(
                    "translations must have shape ({j}, 3)"
                )));
            }
            pose.translations = vec3s_from(&v, "translations")?;
        }
        Ok(Pose { skeleton: sk, pose })
    }

    /// Pose.rest(skeleton): the skeleton's rest (bind) pose.
    #[staticmethod]
    fn rest(skeleton: &Skeleton) -> Pose {
        skeleton.rest_pose()
    }

    fn __repr__(&self) -> String {
        format!("<osteon.Pose of {} joints>", self.pose.len())
    }

    #[getter]
    fn skeleton(&self) -> Skeleton {
        Skeleton {
            inner: self.skeleton.clone(),
        }
    }

    /// Local rotations, (J, 4) quaternions (x, y, z, w). A copy.
    #[getter]
    fn rotations<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        quat_array(py, &self.pose.rotations, &[self.pose.len()])
    }

    /// Local translations, (J, 3). A copy.
    #[getter]
    fn translations<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        vec3_array(py, &self.pose.translations, &[self.pose.len()])
    }

    /// Model-space matrices (J, 4, 4), `m[j] @ [x, y, z, 1]` maps joint j's frame to
    /// the model's.
    fn world_matrices<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let m = self.model()?;
        Ok(mat_array(py, &m, &[m.len()]))
    }

    /// Model-space joint positions (J, 3).
    #[pyo3(signature = (dtype=None))]
    fn world_positions<'py>(
        &self,
        py: Python<'py>,
        dtype: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let m = self.model()?;
        let p: Vec<Vec3> = m.iter().map(|m| m.w_axis.truncate()).collect();
        with_dtype(vec3_array(py, &p, &[p.len()]), dtype)
    }
}

impl Pose {
    pub(crate) fn model(&self) -> PyResult<Vec<Mat4>> {
        let mut m = vec![Mat4::IDENTITY; self.skeleton.len()];
        osteon::forward_kinematics(&self.skeleton, self.pose.as_ref(), &mut m)
            .map_err(value_error)?;
        Ok(m)
    }
}

/// pose_distance(a, b) -> float: the sum over joints of the squared distance between
/// their model-space positions; the poses must belong to skeletons with the same joints.
#[pyfunction]
pub(crate) fn pose_distance(a: &Pose, b: &Pose) -> PyResult<f64> {
    let (ma, mb) = (a.model()?, b.model()?);
    osteon::pose_distance(&a.skeleton, &ma, &b.skeleton, &mb).map_err(value_error)
}
