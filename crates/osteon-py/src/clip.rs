//! Clips: BVH read and written, sampled, resampled, world positions of every frame.

use crate::*;

/// A clip: a skeleton, a frame time and per-frame local rotations and translations.
/// Clips are immutable: resample, trim and scaled return new clips.
#[pyclass(module = "osteon", frozen)]
pub(crate) struct Clip {
    pub(crate) inner: Arc<osteon::Clip>,
    pub(crate) skeleton: Arc<osteon::Skeleton>,
    pub(crate) warnings: Vec<String>,
}

impl Clip {
    pub(crate) fn wrap(clip: osteon::Clip, warnings: Vec<String>) -> Clip {
        let skeleton = Arc::new(clip.skeleton().clone());
        Clip {
            inner: Arc::new(clip),
            skeleton,
            warnings,
        }
    }

    pub(crate) fn from_bvh(b: bvh::Bvh) -> Clip {
        let w = b.warnings.iter().map(|w| w.to_string()).collect();
        Clip::wrap(b.clip, w)
    }

    pub(crate) fn check_frame(&self, i: usize) -> PyResult<()> {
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
        let rot = quats_from(&r, "rotations")?;
        let tr = vec3s_from(&t, "translations")?;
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

/// read_bvh(path, *, positions="replace", strict=False, lenient=False) -> Clip
///
/// positions: "replace" (position channels replace the OFFSET: Blender, bvhio) or "add"
/// (OFFSET + channels: three.js). strict: more frame lines than declared is an error.
/// lenient: a truncated file gives its frames, duplicate names are renamed. Problems
/// raise osteon.ParseError (a ValueError) with file, line and column.
#[pyfunction]
#[pyo3(signature = (path, *, positions="replace", strict=false, lenient=false))]
pub(crate) fn read_bvh(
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
pub(crate) fn parse_bvh(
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
pub(crate) fn example(name: &str) -> PyResult<Clip> {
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
