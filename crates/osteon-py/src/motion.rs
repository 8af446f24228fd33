//! `osteon.motion`: motion graphs from clips (a graph, random walks, its distance
//! matrix), the interpreter free while the core works.

use crate::*;
use osteon::motion::{distance::DistanceMatrix, synth, GraphOptions, MotionGraph};

/// "windowed" or "pose".
fn metric(name: &str) -> PyResult<osteon::motion::distance::Metric> {
    match name {
        "windowed" => Ok(osteon::motion::distance::Metric::Windowed),
        "pose" => Ok(osteon::motion::distance::Metric::Pose),
        _ => Err(PyValueError::new_err(format!(
            "distance must be \"windowed\" or \"pose\", got {name:?}"
        ))),
    }
}

fn clips_of(clips: Vec<PyRef<'_, Clip>>) -> Vec<osteon::Clip> {
    clips.iter().map(|c| (*c.inner).clone()).collect()
}

/// A motion graph over clips of one skeleton (Kovar et al. 2002).
#[pyclass(module = "osteon.motion", frozen)]
pub(crate) struct Graph {
    graph: MotionGraph,
    clips: Vec<osteon::Clip>,
}

#[pymethods]
impl Graph {
    /// Graph.build(clips, fps=30, window=10, threshold=None, distance="windowed") -> Graph
    ///
    /// The clips resampled to `fps`, transitions at the local minima of the windowed
    /// point-cloud distance (`distance="pose"`: the core's plain pose distance, for
    /// comparison) below `threshold` (root mean square, the clips' units; None: the
    /// median of the local minima), pruned to the largest strongly connected
    /// component.
    #[staticmethod]
    #[pyo3(signature = (clips, fps=30.0, window=10, threshold=None, distance="windowed"))]
    fn build(
        py: Python<'_>,
        clips: Vec<PyRef<'_, Clip>>,
        fps: Option<f64>,
        window: usize,
        threshold: Option<f32>,
        distance: &str,
    ) -> PyResult<Graph> {
        let clips = clips_of(clips);
        let o = GraphOptions {
            fps,
            window,
            metric: metric(distance)?,
            threshold,
        };
        py.detach(|| {
            let clips = MotionGraph::prepare(&clips, &o)?;
            let graph = MotionGraph::build(&clips, &o)?;
            Ok::<_, osteon::motion::MotionError>(Graph { graph, clips })
        })
        .map_err(value_error)
    }

    /// The transitions: an (T, 4) int64 array of rows (from clip, from frame, to
    /// clip, to frame): the blend runs from the window starting at the first frame
    /// into the window ending at the second, then the walk goes on after it.
    #[getter]
    fn transitions<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        let g = &self.graph;
        let rows: Vec<i64> = g
            .transitions
            .iter()
            .flat_map(|t| {
                let ((a, f), (b, h)) = (g.locate(t.from), g.locate(t.to));
                [a as i64, f as i64, b as i64, h as i64]
            })
            .collect();
        let n = rows.len() / 4;
        Array2::from_shape_vec((n, 4), rows)
            .expect("four a row")
            .into_pyarray(py)
            .into_any()
    }

    /// The threshold the transitions are below.
    #[getter]
    fn threshold(&self) -> f32 {
        self.graph.threshold
    }

    /// The window (frames a blend lasts) and the frame time.
    #[getter]
    fn window(&self) -> usize {
        self.graph.window
    }

    #[getter]
    fn frame_time(&self) -> f64 {
        self.graph.frame_time
    }

    /// walk(seconds, seed=0, plant_feet=False) -> (Clip, report): a random walk
    /// through the graph (with `plant_feet`, the feet kept planted through the blends
    /// by footlock: the legs of the window after each blend change too);
    /// report: {"segments": [{"source", "start", "end"}], "transitions": [{"from":
    /// (clip, frame), "to": (clip, frame), "frame"}]}.
    #[pyo3(signature = (seconds, seed=0, plant_feet=false))]
    fn walk<'py>(
        &self,
        py: Python<'py>,
        seconds: f64,
        seed: u64,
        plant_feet: bool,
    ) -> PyResult<(Clip, Bound<'py, pyo3::types::PyDict>)> {
        if !(seconds.is_finite() && seconds > 0.0 && seconds <= 86_400.0) {
            return Err(PyValueError::new_err(format!(
                "seconds must be in (0, 86400], got {seconds}"
            )));
        }
        let (clip, report) = py
            .detach(|| synth::walk_with(&self.graph, &self.clips, seconds, seed, plant_feet))
            .map_err(value_error)?;
        let d = report_dict(py, &report)?;
        Ok((Clip::wrap(clip, Vec::new()), d))
    }

    /// follow(path, max_seconds=600) -> (Clip, report): a walk that follows `path`, an
    /// (N, 2) array of floor points (x, z; the clips' units), from its start to its
    /// end, by branch and bound over the graph (Kovar et al. §5); the report as
    /// `walk`'s. A path the graph cannot finish ends after `max_seconds`.
    #[pyo3(signature = (path, max_seconds=600.0, plant_feet=false))]
    fn follow<'py>(
        &self,
        py: Python<'py>,
        path: &Bound<'py, PyAny>,
        max_seconds: f64,
        plant_feet: bool,
    ) -> PyResult<(Clip, Bound<'py, pyo3::types::PyDict>)> {
        let (flat, _) = float_array(path, "path", "(N, 2)", 2, &[2])?;
        if !(max_seconds.is_finite() && max_seconds > 0.0 && max_seconds <= 86_400.0) {
            return Err(PyValueError::new_err(format!(
                "max_seconds must be in (0, 86400], got {max_seconds}"
            )));
        }
        let points: Vec<osteon::glam::Vec2> = flat
            .chunks_exact(2)
            .map(|p| osteon::glam::Vec2::new(p[0], p[1]))
            .collect();
        let path = osteon::motion::path::FloorPath::new(&points).map_err(value_error)?;
        let options = osteon::motion::path::PathOptions {
            max_seconds,
            plant_feet,
            ..Default::default()
        };
        let (clip, report) = py
            .detach(|| osteon::motion::path::follow(&self.graph, &self.clips, &path, &options))
            .map_err(value_error)?;
        Ok((Clip::wrap(clip, Vec::new()), report_dict(py, &report)?))
    }
}

/// A walk's report as a dict: {"segments": [{"source", "start", "end"}],
/// "transitions": [{"from": (clip, frame), "to": (clip, frame), "frame"}]}.
fn report_dict<'py>(
    py: Python<'py>,
    report: &osteon::motion::Report,
) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
    let d = pyo3::types::PyDict::new(py);
    let segments = pyo3::types::PyList::empty(py);
    for s in &report.segments {
        let e = pyo3::types::PyDict::new(py);
        e.set_item("source", s.source)?;
        e.set_item("start", s.start)?;
        e.set_item("end", s.end)?;
        segments.append(e)?;
    }
    let transitions = pyo3::types::PyList::empty(py);
    for t in &report.transitions {
        let e = pyo3::types::PyDict::new(py);
        e.set_item("from", t.from)?;
        e.set_item("to", t.to)?;
        e.set_item("frame", t.frame)?;
        transitions.append(e)?;
    }
    d.set_item("segments", segments)?;
    d.set_item("transitions", transitions)?;
    Ok(d)
}

/// distance_matrix(clips, window=10) -> (N, N) float32
///
/// The windowed point-cloud distance (root mean square after the best floor
/// alignment) from the window starting at frame i to the window ending at frame j,
/// frames numbered one clip after the other, NaN where a window would leave its clip.
/// The clips are taken at their own frame rate (resample them first for another).
#[pyfunction]
#[pyo3(signature = (clips, window=10, distance="windowed"))]
pub(crate) fn distance_matrix<'py>(
    py: Python<'py>,
    clips: Vec<PyRef<'_, Clip>>,
    window: usize,
    distance: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let clips = clips_of(clips);
    let metric = metric(distance)?;
    let m = py
        .detach(|| {
            let o = GraphOptions {
                fps: None,
                window,
                ..GraphOptions::default()
            };
            let clips = MotionGraph::prepare(&clips, &o)?;
            DistanceMatrix::with_metric(&clips, window, metric)
        })
        .map_err(value_error)?;
    let n = m.frames;
    Ok(shaped(py, m.d, &[n, n], &[]))
}

/// A motion-matching feature database over clips of one skeleton (Clavet 2016): a
/// row of 27 normalised features a frame (feet positions and velocities, hip
/// velocity, the trajectory 20, 40 and 60 frames on), searched exactly.
#[pyclass(module = "osteon.motion", frozen)]
pub(crate) struct MatchingDatabase {
    db: osteon::motion::MatchingDatabase,
}

#[pymethods]
impl MatchingDatabase {
    /// MatchingDatabase(clips, fps=60, horizons=(20, 40, 60), weights=(0.75, 1, 1, 1, 1.5),
    /// margin=20, mirror=False)
    ///
    /// The clips resampled to `fps` (None: as they are, one frame rate), features
    /// weighted by group (foot positions, foot velocities, hip velocity, trajectory
    /// positions, trajectory directions), no row for the last `margin` frames of a
    /// clip; with `mirror`, each clip's left-right mirror image is added after them.
    #[new]
    #[pyo3(signature = (clips, fps=Some(60.0), horizons=(20, 40, 60), weights=(0.75, 1.0, 1.0, 1.0, 1.5), margin=20, mirror=false))]
    fn new(
        py: Python<'_>,
        clips: Vec<PyRef<'_, Clip>>,
        fps: Option<f64>,
        horizons: (usize, usize, usize),
        weights: (f32, f32, f32, f32, f32),
        margin: usize,
        mirror: bool,
    ) -> PyResult<MatchingDatabase> {
        let clips = clips_of(clips);
        let w = [weights.0, weights.1, weights.2, weights.3, weights.4];
        if w.iter().any(|x| !(x.is_finite() && *x >= 0.0)) {
            return Err(PyValueError::new_err(format!(
                "weights must be finite and not negative, got {w:?}"
            )));
        }
        let o = osteon::motion::MatchingOptions {
            fps,
            horizons: [horizons.0, horizons.1, horizons.2],
            weights: w,
            margin,
            mirror,
        };
        let db = py
            .detach(|| osteon::motion::MatchingDatabase::new(&clips, &o))
            .map_err(value_error)?;
        Ok(MatchingDatabase { db })
    }

    fn __len__(&self) -> usize {
        self.db.len()
    }

    /// The normalised features: (N, 27) float32, a row a database frame.
    #[getter]
    fn features<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        let d = osteon::motion::features::FEATURES;
        shaped(py, self.db.features.clone(), &[self.db.len(), d], &[])
    }

    /// The raw value of feature `d` is `features[:, d] * scale[d] + mean[d]`.
    #[getter]
    fn mean<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        shaped(py, self.db.mean.to_vec(), &[self.db.mean.len()], &[])
    }

    #[getter]
    fn scale<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        shaped(py, self.db.scale.to_vec(), &[self.db.scale.len()], &[])
    }

    #[getter]
    fn frame_time(&self) -> f64 {
        self.db.frame_time
    }

    /// The database's clips (resampled; mirrored copies after the originals).
    #[getter]
    fn clips(&self) -> Vec<Clip> {
        self.db
            .clips
            .iter()
            .map(|c| Clip::wrap(c.clone(), Vec::new()))
            .collect()
    }

    /// frame(i) -> (clip, frame): where row i comes from.
    fn frame(&self, i: usize) -> PyResult<(usize, usize)> {
        if i >= self.db.len() {
            return Err(PyIndexError::new_err(format!(
                "row {i} of a database of {} rows",
                self.db.len()
            )));
        }
        Ok(self.db.frame(i))
    }

    /// query(features, k=1) -> (indices, distances)
    ///
    /// The k rows nearest each query (Euclidean, in the normalised feature space),
    /// nearest first, exactly as a scan of every row finds them: `features` (27,)
    /// gives (k,) arrays, (Q, 27) gives (Q, k).
    #[pyo3(signature = (features, k=1))]
    fn query<'py>(
        &self,
        py: Python<'py>,
        features: &Bound<'py, PyAny>,
        k: usize,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let d = osteon::motion::features::FEATURES;
        let one = features
            .getattr("ndim")
            .and_then(|n| n.extract::<usize>())
            .is_ok_and(|n| n == 1);
        let (flat, shape) = if one {
            float_array(features, "features", "(27,) or (Q, 27)", 1, &[d])?
        } else {
            float_array(features, "features", "(27,) or (Q, 27)", 2, &[d])?
        };
        if k == 0 || k > self.db.len() {
            return Err(PyValueError::new_err(format!(
                "k must be 1 to the {} rows, got {k}",
                self.db.len()
            )));
        }
        if flat.iter().any(|x| !x.is_finite()) {
            return Err(PyValueError::new_err("features must be finite"));
        }
        let q = flat.len() / d;
        let (idx, dist) = py.detach(|| {
            let mut scratch = osteon::motion::search::SearchScratch::default();
            let mut found = Vec::with_capacity(k);
            let (mut idx, mut dist) = (Vec::with_capacity(q * k), Vec::with_capacity(q * k));
            for row in flat.chunks_exact(d) {
                self.db.index.nearest(row, k, &mut scratch, &mut found);
                idx.extend(found.iter().map(|&(_, r)| r as i64));
                dist.extend(found.iter().map(|&(e, _)| e.sqrt()));
            }
            (idx, dist)
        });
        let lead: Vec<usize> = if shape.len() == 1 {
            vec![k]
        } else {
            vec![q, k]
        };
        let idx = ArrayD::from_shape_vec(IxDyn(&lead), idx)
            .expect("k a query")
            .into_pyarray(py)
            .into_any();
        Ok((idx, shaped(py, dist, &lead, &[])))
    }

    /// steer(velocities, facings=None, halflife=0.1) -> (Clip, switches)
    ///
    /// A character steered a frame at a time (the database's frame time): row f of
    /// `velocities` (F, 3) is the velocity over the floor asked at frame f (the
    /// clips' units a second; y is ignored), `facings` (F,) the facing asked
    /// (radians about +Y, 0 facing +Z; None: where it goes). Returns the clip played
    /// (root in the world) and the frames where playback switched (int64).
    #[pyo3(signature = (velocities, facings=None, halflife=0.1))]
    fn steer<'py>(
        &self,
        py: Python<'py>,
        velocities: &Bound<'py, PyAny>,
        facings: Option<&Bound<'py, PyAny>>,
        halflife: f32,
    ) -> PyResult<(Clip, Bound<'py, PyAny>)> {
        let (v, shape) = float_array(velocities, "velocities", "(F, 3)", 2, &[3])?;
        let frames = shape[0];
        let face = match facings {
            Some(f) => {
                let (a, s) = float_array(f, "facings", "(F,)", 1, &[])?;
                if s[0] != frames {
                    return Err(PyValueError::new_err(format!(
                        "facings has {} rows, velocities {frames}",
                        s[0]
                    )));
                }
                Some(a)
            }
            None => None,
        };
        if frames == 0
            || v.iter()
                .chain(face.iter().flatten())
                .any(|x| !x.is_finite())
        {
            return Err(PyValueError::new_err(
                "velocities must have at least one row, and all values be finite",
            ));
        }
        if !(halflife.is_finite() && halflife >= 0.0) {
            return Err(PyValueError::new_err(format!(
                "halflife must be finite and not negative, got {halflife}"
            )));
        }
        let options = osteon::motion::ControllerOptions {
            halflife,
            ..Default::default()
        };
        let (clip, trace) = py
            .detach(|| {
                osteon::motion::controller::steer(&self.db, options, frames, |f| {
                    osteon::motion::Steer {
                        velocity: Vec3::new(v[3 * f], v[3 * f + 1], v[3 * f + 2]),
                        facing: face.as_ref().map(|a| a[f]),
                    }
                })
            })
            .map_err(value_error)?;
        let n = trace.switches.len();
        let switches = Array1::from_shape_vec(
            n,
            trace.switches.iter().map(|&f| f as i64).collect::<Vec<_>>(),
        )
        .expect("one a switch")
        .into_pyarray(py)
        .into_any();
        Ok((Clip::wrap(clip, Vec::new()), switches))
    }
}

/// _window_positions(clips, window) -> (positions (N, J, 3) float32, starts (C + 1,) int64)
///
/// What `distance_matrix` computes from, for its blocks on a Dask cluster: every
/// joint's model position at every frame, clip after clip (joints in the first
/// clip's order), after the same checks (one rig, each clip a window long).
#[pyfunction]
pub(crate) fn _window_positions<'py>(
    py: Python<'py>,
    clips: Vec<PyRef<'_, Clip>>,
    window: usize,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let clips = clips_of(clips);
    let (pos, starts, joints) = py
        .detach(|| {
            let o = GraphOptions {
                fps: None,
                window,
                ..GraphOptions::default()
            };
            let clips = MotionGraph::prepare(&clips, &o)?;
            let (pos, starts) = osteon::motion::distance::window_positions(&clips, window)?;
            let starts: Vec<i64> = starts.iter().map(|&s| s as i64).collect();
            Ok::<_, osteon::motion::MotionError>((pos, starts, clips[0].num_joints()))
        })
        .map_err(value_error)?;
    let n = pos.len() / joints.max(1);
    let starts = Array1::from_vec(starts).into_pyarray(py).into_any();
    Ok((vec3_array(py, &pos, &[n, joints]), starts))
}

/// _distance_block(positions, starts, window, rows, cols) -> (R, C) float32
///
/// The block of the distance matrix from the windows starting at frames
/// `rows = (r0, r1)` to those ending at `cols = (c0, c1)`, from `_window_positions`'s
/// arrays: what a Dask worker computes.
#[pyfunction]
pub(crate) fn _distance_block<'py>(
    py: Python<'py>,
    positions: &Bound<'py, PyAny>,
    starts: Vec<usize>,
    window: usize,
    rows: (usize, usize),
    cols: (usize, usize),
) -> PyResult<Bound<'py, PyAny>> {
    let (flat, shape) = float_array(positions, "positions", "(N, J, 3)", 3, &[3])?;
    let (n, joints) = (shape[0], shape[1]);
    let sorted = starts.windows(2).all(|w| w[0] <= w[1]);
    if joints == 0
        || starts.first() != Some(&0)
        || starts.last() != Some(&n)
        || !sorted
        || window < 2
    {
        return Err(PyValueError::new_err(format!(
            "starts must rise from 0 to the {n} frames and the window be at least 2, got {starts:?} and {window}"
        )));
    }
    if rows.0 > rows.1 || rows.1 > n || cols.0 > cols.1 || cols.1 > n {
        return Err(PyValueError::new_err(format!(
            "rows {rows:?} and cols {cols:?} must be ranges within the {n} frames"
        )));
    }
    let pos = vec3s_from(&flat, "positions")?;
    let out = py.detach(|| {
        let frames = osteon::motion::distance::WindowFrames::new(&pos, joints, &starts, window);
        let mut out = vec![0f32; (rows.1 - rows.0) * (cols.1 - cols.0)];
        frames.block(rows.0..rows.1, cols.0..cols.1, &mut out);
        out
    });
    Ok(shaped(py, out, &[rows.1 - rows.0, cols.1 - cols.0], &[]))
}
