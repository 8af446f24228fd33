//! Python bindings: `import osteon`. Whole arrays in and out (numpy, float32 unless
//! asked otherwise, C-contiguous), so that no loop over frames is ever needed in
//! Python. Every array returned is a copy: changing it never changes the clip. The
//! module holds no animation math: it converts arguments, calls the core, converts
//! results; the interpreter lock is released while the core works.

use numpy::ndarray::{Array1, Array2, ArrayD, IxDyn};

/// The module's own allocations (clips, meshes, the arrays handed to numpy) come from
/// mimalloc, which keeps freed memory for a while: reading file after file, the
/// large buffers reuse pages the process already has, where the system allocator
/// gives them back and the kernel must fault and zero them again (a third of the
/// time of `read_bvh` + `world_positions` on a 3 MB file here).
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use osteon::glam::{Mat4, Quat, Vec3};
use osteon::io::bvh::{self, ReadOptions};
use osteon::{Channel, ChannelLayout, JointDef, PositionMode, Wrap};
use pyo3::exceptions::{PyFileNotFoundError, PyIndexError, PyOSError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyBytes;
use std::mem::MaybeUninit;
use std::sync::Arc;

pyo3::create_exception!(
    osteon,
    ParseError,
    PyValueError,
    "A file could not be read. Attributes: file (str or None), line, column (from 1), message."
);

/// Frames per chunk of a long batch: between chunks the interpreter gets a chance to
/// deliver Ctrl-C (KeyboardInterrupt).
/// Large enough that a whole clip of a few minutes is one chunk (split over the cores
/// in the core), small enough that Ctrl-C waits a few milliseconds at most.
const CHUNK: usize = 16384;

fn parse_error(py: Python<'_>, e: &osteon::io::ParseError) -> PyErr {
    let err = ParseError::new_err(e.to_string());
    let v = err.value(py);
    let file = e.file.as_ref().map(|p| p.to_string_lossy().into_owned());
    let _ = v.setattr("file", file);
    let _ = v.setattr("line", e.line);
    let _ = v.setattr("column", e.column);
    let _ = v.setattr("message", e.message.clone());
    err
}

fn io_error(py: Python<'_>, e: osteon::io::Error) -> PyErr {
    match e {
        osteon::io::Error::Parse(p) => parse_error(py, &p),
        osteon::io::Error::Io { path, source } if source.kind() == std::io::ErrorKind::NotFound => {
            PyFileNotFoundError::new_err(format!("{}: {source}", path.display()))
        }
        e @ osteon::io::Error::Io { .. } => PyOSError::new_err(e.to_string()),
        e => PyValueError::new_err(e.to_string()),
    }
}

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

fn read_options(positions: &str, strict: bool, lenient: bool) -> PyResult<ReadOptions> {
    let positions = match positions {
        "replace" => PositionMode::Replace,
        "add" => PositionMode::Add,
        other => {
            return Err(PyValueError::new_err(format!(
                "positions must be 'replace' or 'add', got {other:?}"
            )))
        }
    };
    if strict && lenient {
        return Err(PyValueError::new_err(
            "strict and lenient exclude each other",
        ));
    }
    let base = if strict {
        ReadOptions::strict()
    } else if lenient {
        ReadOptions::lenient()
    } else {
        ReadOptions::default()
    };
    Ok(ReadOptions { positions, ..base })
}

fn wrap(looped: bool) -> Wrap {
    if looped {
        Wrap::Loop
    } else {
        Wrap::Clamp
    }
}

/// Converts to the requested dtype when one is given (the core computes float32).
fn with_dtype<'py>(
    arr: Bound<'py, PyAny>,
    dtype: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    match dtype {
        None => Ok(arr),
        Some(d) => arr.call_method1("astype", (d,)),
    }
}

/// A float array argument as a flat f32 vector, after checking its shape against
/// `tail` (the trailing dimensions; `None` for "any"). Float64 input is converted.
fn float_array(
    obj: &Bound<'_, PyAny>,
    name: &str,
    expected: &str,
    ndim: usize,
    tail: &[usize],
) -> PyResult<(Vec<f32>, Vec<usize>)> {
    let (data, shape): (Vec<f32>, Vec<usize>) =
        if let Ok(a) = obj.extract::<PyReadonlyArrayDyn<'_, f32>>() {
            (a.as_array().iter().copied().collect(), a.shape().to_vec())
        } else if let Ok(a) = obj.extract::<PyReadonlyArrayDyn<'_, f64>>() {
            (
                a.as_array().iter().map(|&v| v as f32).collect(),
                a.shape().to_vec(),
            )
        } else {
            let kind = match obj.getattr("dtype") {
                Ok(d) => format!("an array of dtype {d}"),
                Err(_) => format!("a {}", obj.get_type().name()?),
            };
            return Err(PyTypeError::new_err(format!(
                "{name} must be a float32 numpy array of shape {expected}, got {kind}"
            )));
        };
    let tail_ok = shape.len() >= tail.len() && shape[shape.len() - tail.len()..] == *tail;
    if shape.len() != ndim || !tail_ok {
        return Err(PyValueError::new_err(format!(
            "{name} must have shape {expected}, got {shape:?}"
        )));
    }
    Ok((data, shape))
}

/// A float32 array of `lead` dimensions followed by `tail`, from flat values.
fn shaped<'py>(
    py: Python<'py>,
    flat: Vec<f32>,
    lead: &[usize],
    tail: &[usize],
) -> Bound<'py, PyAny> {
    let shape: Vec<usize> = lead.iter().chain(tail).copied().collect();
    ArrayD::from_shape_vec(IxDyn(&shape), flat)
        .expect("sizes match the shape")
        .into_pyarray(py)
        .into_any()
}

fn vec3_array<'py>(py: Python<'py>, v: &[Vec3], lead: &[usize]) -> Bound<'py, PyAny> {
    shaped(
        py,
        v.iter().flat_map(|p| p.to_array()).collect(),
        lead,
        &[3],
    )
}

fn quat_array<'py>(py: Python<'py>, q: &[Quat], lead: &[usize]) -> Bound<'py, PyAny> {
    shaped(
        py,
        q.iter().flat_map(|q| q.to_array()).collect(),
        lead,
        &[4],
    )
}

/// Matrices as numpy expects them, `m[row][col]`, so that `m @ [x, y, z, 1]` applies.
fn mat_array<'py>(py: Python<'py>, m: &[Mat4], lead: &[usize]) -> Bound<'py, PyAny> {
    shaped(
        py,
        m.iter()
            .flat_map(|m| m.transpose().to_cols_array())
            .collect(),
        lead,
        &[4, 4],
    )
}

/// A skeleton: joints in depth-first order, each parent before its children; end
/// sites are leaf joints flagged in `end_sites`.
#[pyclass(module = "osteon", frozen)]
struct Skeleton {
    inner: Arc<osteon::Skeleton>,
}

#[pymethods]
impl Skeleton {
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

fn parse_layout(s: &str) -> Result<ChannelLayout, String> {
    let mut v = Vec::new();
    for w in s.split_whitespace() {
        v.push(Channel::parse(w.as_bytes()).ok_or_else(|| format!("unknown channel {w:?}"))?);
    }
    ChannelLayout::new(&v).map_err(|c| format!("channel {} listed twice", c.name()))
}

impl Skeleton {
    fn check(&self, joint: usize) -> PyResult<()> {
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
struct Pose {
    skeleton: Arc<osteon::Skeleton>,
    pose: osteon::Pose,
}

#[pymethods]
impl Pose {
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
    fn model(&self) -> PyResult<Vec<Mat4>> {
        let mut m = vec![Mat4::IDENTITY; self.skeleton.len()];
        osteon::forward_kinematics(&self.skeleton, self.pose.as_ref(), &mut m)
            .map_err(value_error)?;
        Ok(m)
    }
}

/// A clip: a skeleton, a frame time and per-frame local rotations and translations.
/// Clips are immutable: resample, trim and scaled return new clips.
#[pyclass(module = "osteon", frozen)]
struct Clip {
    inner: Arc<osteon::Clip>,
    skeleton: Arc<osteon::Skeleton>,
    warnings: Vec<String>,
}

impl Clip {
    fn wrap(clip: osteon::Clip, warnings: Vec<String>) -> Clip {
        let skeleton = Arc::new(clip.skeleton().clone());
        Clip {
            inner: Arc::new(clip),
            skeleton,
            warnings,
        }
    }

    fn from_bvh(b: bvh::Bvh) -> Clip {
        let w = b.warnings.iter().map(|w| w.to_string()).collect();
        Clip::wrap(b.clip, w)
    }

    fn check_frame(&self, i: usize) -> PyResult<()> {
        if i < self.inner.num_frames() {
            Ok(())
        } else {
            Err(PyIndexError::new_err(format!(
                "frame {i} does not exist: the clip has {} frames",
                self.inner.num_frames()
            )))
        }
    }
}

#[pymethods]
impl Clip {
    /// Clip.from_arrays(skeleton, frame_time, rotations, translations)
    ///
    /// rotations: (F, J, 4) quaternions (x, y, z, w), normalised here; translations:
    /// (F, J, 3); frame_time in seconds.
    #[staticmethod]
    fn from_arrays(
        skeleton: &Skeleton,
        frame_time: f64,
        rotations: &Bound<'_, PyAny>,
        translations: &Bound<'_, PyAny>,
    ) -> PyResult<Clip> {
        let j = skeleton.inner.len();
        let (r, rs) = float_array(rotations, "rotations", &format!("(F, {j}, 4)"), 3, &[j, 4])?;
        let (t, ts) = float_array(
            translations,
            "translations",
            &format!("({}, {j}, 3)", rs[0]),
            3,
            &[j, 3],
        )?;
        if ts[0] != rs[0] {
            return Err(PyValueError::new_err(format!(
                "rotations has {} frames, translations has {}",
                rs[0], ts[0]
            )));
        }
        let rot: Vec<Quat> = r
            .chunks_exact(4)
            .map(|c| Quat::from_xyzw(c[0], c[1], c[2], c[3]).normalize())
            .collect();
        if rot.iter().any(|q| !q.is_finite()) {
            return Err(PyValueError::new_err(
                "rotations holds a zero or non-finite quaternion",
            ));
        }
        let tr: Vec<Vec3> = t
            .chunks_exact(3)
            .map(|c| Vec3::new(c[0], c[1], c[2]))
            .collect();
        if tr.iter().any(|v| !v.is_finite()) {
            return Err(PyValueError::new_err(
                "translations holds a non-finite value",
            ));
        }
        let clip = osteon::Clip::new((*skeleton.inner).clone(), frame_time, rot, tr)
            .map_err(value_error)?;
        Ok(Clip::wrap(clip, Vec::new()))
    }

    fn __repr__(&self) -> String {
        format!(
            "<osteon.Clip {} frames at {:.4} fps, {} joints>",
            self.inner.num_frames(),
            self.inner.fps(),
            self.inner.num_joints()
        )
    }

    fn __len__(&self) -> usize {
        self.inner.num_frames()
    }

    #[getter]
    fn skeleton(&self) -> Skeleton {
        Skeleton {
            inner: self.skeleton.clone(),
        }
    }

    /// Seconds between frames, as the file gives it.
    #[getter]
    fn frame_time(&self) -> f64 {
        self.inner.frame_time()
    }

    #[getter]
    fn fps(&self) -> f64 {
        self.inner.fps()
    }

    #[getter]
    fn num_frames(&self) -> usize {
        self.inner.num_frames()
    }

    #[getter]
    fn num_joints(&self) -> usize {
        self.inner.num_joints()
    }

    /// Time of the last frame, (num_frames - 1) * frame_time.
    #[getter]
    fn duration(&self) -> f64 {
        self.inner.duration()
    }

    /// What the reader found worth a warning, as text.
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.warnings.clone()
    }

    /// Local rotations of every joint at every frame: (F, J, 4) quaternions
    /// (x, y, z, w), float32. A copy: changing it does not change the clip.
    #[getter]
    fn rotations<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        quat_array(
            py,
            self.inner.rotations(),
            &[self.inner.num_frames(), self.inner.num_joints()],
        )
    }

    /// Local translations of every joint at every frame: (F, J, 3), float32. A copy.
    #[getter]
    fn translations<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        vec3_array(
            py,
            self.inner.translations(),
            &[self.inner.num_frames(), self.inner.num_joints()],
        )
    }

    /// The BVH channel values of every frame, (F, C), degrees and file units: those read
    /// from the file for an unedited clip, otherwise computed from the rotations.
    #[getter]
    fn channel_values<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f32>> {
        let c = self.inner.skeleton().channel_count();
        let v = self.inner.channel_values().into_owned();
        Array2::from_shape_vec((self.inner.num_frames(), c), v)
            .expect("sizes")
            .into_pyarray(py)
    }

    /// Model-space joint positions at every frame: (F, J, 3), one call. dtype: e.g.
    /// numpy.float64 for a float64 copy.
    #[pyo3(signature = (dtype=None))]
    fn world_positions<'py>(
        &self,
        py: Python<'py>,
        dtype: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (f, j) = (self.inner.num_frames(), self.inner.num_joints());
        // Written in place into the buffer numpy will own: no copy, and no pass to
        // zero it first.
        let mut flat: Vec<f32> = Vec::with_capacity(f * j * 3);
        let spare = &mut flat.spare_capacity_mut()[..f * j * 3];
        // SAFETY: three f32 are one Vec3 (same alignment, no padding).
        let out = unsafe {
            std::slice::from_raw_parts_mut(spare.as_mut_ptr() as *mut MaybeUninit<Vec3>, f * j)
        };
        for start in (0..f).step_by(CHUNK) {
            let end = (start + CHUNK).min(f);
            let clip = self.inner.clone();
            let slice = &mut out[start * j..end * j];
            py.detach(|| clip.world_positions_uninit(start..end, slice).map(|_| ()))
                .map_err(value_error)?;
            py.check_signals()?;
        }
        // SAFETY: every chunk was written (an error returned above).
        unsafe { flat.set_len(f * j * 3) };
        with_dtype(shaped(py, flat, &[f, j], &[3]), dtype)
    }

    /// Model-space matrices at every frame: (F, J, 4, 4).
    fn world_matrices<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let (f, j) = (self.inner.num_frames(), self.inner.num_joints());
        let mut out = vec![Mat4::IDENTITY; f * j];
        for start in (0..f).step_by(CHUNK) {
            let end = (start + CHUNK).min(f);
            let clip = self.inner.clone();
            let slice = &mut out[start * j..end * j];
            py.detach(|| clip.world_matrices(start..end, slice))
                .map_err(value_error)?;
            py.check_signals()?;
        }
        Ok(mat_array(py, &out, &[f, j]))
    }

    /// Model-space joint positions at arbitrary times (seconds): (T, J, 3). Between
    /// frames, slerp for rotations and linear for translations; outside the clip,
    /// clamped, or wrapped around when loop=True.
    #[pyo3(signature = (times, r#loop=false, dtype=None))]
    fn world_positions_at<'py>(
        &self,
        py: Python<'py>,
        times: Vec<f64>,
        r#loop: bool,
        dtype: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let j = self.inner.num_joints();
        let mut out = vec![Vec3::ZERO; times.len() * j];
        for (ts, o) in times.chunks(CHUNK).zip(out.chunks_mut(CHUNK * j.max(1))) {
            let clip = self.inner.clone();
            py.detach(|| clip.world_positions_at(ts, wrap(r#loop), o))
                .map_err(value_error)?;
            py.check_signals()?;
        }
        with_dtype(vec3_array(py, &out, &[times.len(), j]), dtype)
    }

    /// Frame i exactly, as a Pose.
    fn frame(&self, i: usize) -> PyResult<Pose> {
        self.check_frame(i)?;
        let f = self.inner.frame(i);
        Ok(Pose {
            skeleton: self.skeleton.clone(),
            pose: osteon::Pose {
                rotations: f.rotations.to_vec(),
                translations: f.translations.to_vec(),
                scales: Vec::new(),
            },
        })
    }

    /// The pose at time t (seconds): slerp between the two frames around t. A time
    /// outside the clip (0 to duration) is a ValueError, as in `osteon fk` and `osteon
    /// skin`; with loop=True time wraps around instead.
    #[pyo3(signature = (t, r#loop=false))]
    fn sample(&self, t: f64, r#loop: bool) -> PyResult<Pose> {
        if !r#loop {
            self.inner.check_time(t).map_err(value_error)?;
        }
        let mut pose = osteon::Pose::identity(self.inner.num_joints());
        self.inner
            .sample(t, wrap(r#loop), &mut pose)
            .map_err(value_error)?;
        Ok(Pose {
            skeleton: self.skeleton.clone(),
            pose,
        })
    }

    /// A new clip at `fps` frames per second, sampled by slerp.
    fn resample(&self, py: Python<'_>, fps: f64) -> PyResult<Clip> {
        let clip = self.inner.clone();
        let c = py.detach(|| clip.resample(fps)).map_err(value_error)?;
        Ok(Clip::wrap(c, Vec::new()))
    }

    /// The part from `start` to `end` seconds, at the same frame rate.
    fn trim(&self, start: f64, end: f64) -> PyResult<Clip> {
        Ok(Clip::wrap(
            self.inner.trim(start, end).map_err(value_error)?,
            Vec::new(),
        ))
    }

    /// The clip with every offset and translation multiplied by `s` (units).
    fn scaled(&self, s: f32) -> PyResult<Clip> {
        if !(s.is_finite() && s != 0.0) {
            return Err(PyValueError::new_err(format!(
                "scale must be finite and non-zero, got {s}"
            )));
        }
        Ok(Clip::wrap(self.inner.scaled(s), Vec::new()))
    }

    /// Writes the clip as BVH (through a temporary file, renamed when complete).
    fn write_bvh(&self, py: Python<'_>, path: std::path::PathBuf) -> PyResult<()> {
        let clip = self.inner.clone();
        py.detach(|| bvh::write_bvh(&path, &clip))
            .map_err(|e| io_error(py, e))
    }

    /// The clip as BVH text.
    fn to_bvh(&self) -> PyResult<String> {
        let mut v = Vec::new();
        bvh::write_bvh_to(&mut v, &self.inner).map_err(|e| PyOSError::new_err(e.to_string()))?;
        String::from_utf8(v).map_err(value_error)
    }
}

/// A triangle mesh: positions (V, 3), normals (V, 3), uvs (V, 2) or None, faces
/// (T, 3) uint32. Arrays are copies.
#[pyclass(module = "osteon", frozen)]
struct Mesh {
    inner: Arc<osteon::Mesh>,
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
struct SkinWeights {
    inner: Arc<osteon::skin::SkinWeights>,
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
struct GltfSkin {
    inner: Arc<osteon::io::gltf::Skin>,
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
type MeshEntry = (String, Py<Mesh>, Option<usize>, Option<Py<SkinWeights>>);

/// What a glTF file holds: skins and meshes.
#[pyclass(module = "osteon", frozen)]
struct Gltf {
    skins: Vec<Py<GltfSkin>>,
    meshes: Vec<MeshEntry>,
    warnings: Vec<String>,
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
fn read_gltf(py: Python<'_>, path: std::path::PathBuf) -> PyResult<Gltf> {
    let g = py
        .detach(|| osteon::io::gltf::read_gltf(&path))
        .map_err(|e| io_error(py, e))?;
    let skins = g
        .skins
        .into_iter()
        .map(|s| Py::new(py, GltfSkin { inner: Arc::new(s) }))
        .collect::<PyResult<_>>()?;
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
        warnings: g.warnings,
    })
}

/// read_obj(path) -> Mesh
#[pyfunction]
fn read_obj(py: Python<'_>, path: std::path::PathBuf) -> PyResult<Mesh> {
    let m = py
        .detach(|| osteon::io::obj::read_obj(&path))
        .map_err(|e| io_error(py, e))?;
    Ok(Mesh { inner: Arc::new(m) })
}

fn palette_arg(palette: &Bound<'_, PyAny>) -> PyResult<Vec<Mat4>> {
    let (p, _) = float_array(palette, "palette", "(J, 4, 4)", 3, &[4, 4])?;
    // numpy matrices are m[row][col]; glam is column-major.
    Ok(p.chunks_exact(16)
        .map(|c| Mat4::from_cols_array(&c.try_into().expect("16 values")).transpose())
        .collect())
}

fn skin_with(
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
fn lbs(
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
fn dqs(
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

/// body(skeleton, resolution=96, thickness=1.0) -> Mesh: a closed body around the
/// skeleton's rest pose (capsules blended, marching tetrahedra).
#[pyfunction]
#[pyo3(signature = (skeleton, resolution=96, thickness=1.0))]
fn body(py: Python<'_>, skeleton: &Skeleton, resolution: usize, thickness: f32) -> PyResult<Mesh> {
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

fn bind_pose(skeleton: &osteon::Skeleton, bind: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<Vec3>> {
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
fn heat_weights<'py>(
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
fn distance_weights(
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

/// read_bvh(path, *, positions="replace", strict=False, lenient=False) -> Clip
///
/// positions: "replace" (position channels replace the OFFSET: Blender, bvhio) or "add"
/// (OFFSET + channels: three.js). strict: more frame lines than declared is an error.
/// lenient: a truncated file gives its frames, duplicate names are renamed. Problems
/// raise osteon.ParseError (a ValueError) with file, line and column.
#[pyfunction]
#[pyo3(signature = (path, *, positions="replace", strict=false, lenient=false))]
fn read_bvh(
    py: Python<'_>,
    path: std::path::PathBuf,
    positions: &str,
    strict: bool,
    lenient: bool,
) -> PyResult<Clip> {
    let opts = read_options(positions, strict, lenient)?;
    let b = py
        .detach(|| bvh::read_bvh_with(&path, &opts))
        .map_err(|e| io_error(py, e))?;
    Ok(Clip::from_bvh(b))
}

/// parse_bvh(text, *, positions="replace", strict=False, lenient=False) -> Clip
///
/// Like read_bvh, from a str or bytes holding BVH text.
#[pyfunction]
#[pyo3(signature = (text, *, positions="replace", strict=false, lenient=false))]
fn parse_bvh(
    py: Python<'_>,
    text: &Bound<'_, PyAny>,
    positions: &str,
    strict: bool,
    lenient: bool,
) -> PyResult<Clip> {
    let opts = read_options(positions, strict, lenient)?;
    let bytes: Vec<u8> = if let Ok(b) = text.cast::<PyBytes>() {
        b.as_bytes().to_vec()
    } else if let Ok(s) = text.extract::<String>() {
        s.into_bytes()
    } else {
        return Err(PyTypeError::new_err("text must be str or bytes"));
    };
    let b = py
        .detach(|| bvh::parse_bvh(&bytes, &opts))
        .map_err(|e| parse_error(py, &e))?;
    Ok(Clip::from_bvh(b))
}

/// example(name) -> Clip: a built-in clip made by code, "robot" (the lecture's 4-joint
/// arm) or "walker" (a 21-joint humanoid walking).
#[pyfunction]
fn example(name: &str) -> PyResult<Clip> {
    let clip = match name {
        "robot" => osteon::builtin::robot(),
        "walker" => osteon::builtin::walker(),
        other => {
            return Err(PyValueError::new_err(format!(
                "example must be 'robot' or 'walker', got {other:?}"
            )))
        }
    };
    Ok(Clip::wrap(clip, Vec::new()))
}

/// pose_distance(a, b) -> float: the sum over joints of the squared distance between
/// their model-space positions; the poses must belong to skeletons with the same joints.
#[pyfunction]
fn pose_distance(a: &Pose, b: &Pose) -> PyResult<f64> {
    let (ma, mb) = (a.model()?, b.model()?);
    osteon::pose_distance(&a.skeleton, &ma, &b.skeleton, &mb).map_err(value_error)
}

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
    // osteon.skin: the skinning kernels.
    let skin = PyModule::new(m.py(), "skin")?;
    skin.add_function(wrap_pyfunction!(lbs, &skin)?)?;
    skin.add_function(wrap_pyfunction!(dqs, &skin)?)?;
    m.add_submodule(&skin)?;
    // osteon.rig: a body and weights for a bare skeleton.
    let rig = PyModule::new(m.py(), "rig")?;
    rig.add_function(wrap_pyfunction!(body, &rig)?)?;
    rig.add_function(wrap_pyfunction!(heat_weights, &rig)?)?;
    rig.add_function(wrap_pyfunction!(distance_weights, &rig)?)?;
    m.add_submodule(&rig)?;
    Ok(())
}
