//! `osteon.motion`: motion graphs from clips (a graph, random walks, its distance
//! matrix), the interpreter free while the core works.

use crate::*;
use osteon::motion::{distance::DistanceMatrix, synth, GraphOptions, MotionGraph};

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
    /// Graph.build(clips, fps=30, window=10, threshold=None) -> Graph
    ///
    /// The clips resampled to `fps`, transitions at the local minima of the windowed
    /// point-cloud distance below `threshold` (root mean square, the clips' units;
    /// None: the lowest quarter of the local minima), pruned to the largest strongly
    /// connected component.
    #[staticmethod]
    #[pyo3(signature = (clips, fps=30.0, window=10, threshold=None))]
    fn build(
        py: Python<'_>,
        clips: Vec<PyRef<'_, Clip>>,
        fps: Option<f64>,
        window: usize,
        threshold: Option<f32>,
    ) -> PyResult<Graph> {
        let clips = clips_of(clips);
        let o = GraphOptions {
            fps,
            window,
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

    /// walk(seconds, seed=0) -> (Clip, report): a random walk through the graph;
    /// report: {"segments": [{"source", "start", "end"}], "transitions": [{"from":
    /// (clip, frame), "to": (clip, frame), "frame"}]}.
    #[pyo3(signature = (seconds, seed=0))]
    fn walk<'py>(
        &self,
        py: Python<'py>,
        seconds: f64,
        seed: u64,
    ) -> PyResult<(Clip, Bound<'py, pyo3::types::PyDict>)> {
        if !(seconds.is_finite() && seconds > 0.0 && seconds <= 86_400.0) {
            return Err(PyValueError::new_err(format!(
                "seconds must be in (0, 86400], got {seconds}"
            )));
        }
        let (clip, report) = py
            .detach(|| synth::walk(&self.graph, &self.clips, seconds, seed))
            .map_err(value_error)?;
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
        Ok((Clip::wrap(clip, Vec::new()), d))
    }
}

/// distance_matrix(clips, window=10) -> (N, N) float32
///
/// The windowed point-cloud distance (root mean square after the best floor
/// alignment) from the window starting at frame i to the window ending at frame j,
/// frames numbered one clip after the other, NaN where a window would leave its clip.
/// The clips are taken at their own frame rate (resample them first for another).
#[pyfunction]
#[pyo3(signature = (clips, window=10))]
pub(crate) fn distance_matrix<'py>(
    py: Python<'py>,
    clips: Vec<PyRef<'_, Clip>>,
    window: usize,
) -> PyResult<Bound<'py, PyAny>> {
    let clips = clips_of(clips);
    let m = py
        .detach(|| {
            let o = GraphOptions {
                fps: None,
                window,
                threshold: None,
            };
            let clips = MotionGraph::prepare(&clips, &o)?;
            DistanceMatrix::new(&clips, window)
        })
        .map_err(value_error)?;
    let n = m.frames;
    Ok(shaped(py, m.d, &[n, n], &[]))
}
