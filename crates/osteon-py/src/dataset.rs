//! `osteon.dataset`'s core calls: the whole build on this machine's cores, and the
//! pieces the Dask orchestration (python/osteon/dataset.py) hands to workers: read a
//! file, plan in file order, write a range of chunks. Results cross processes as
//! bytes (the core's own format), so that a cluster computes exactly what one process
//! does.

use crate::*;
use osteon::dataset::{self as ds, store, FileResult, Options};
use std::path::PathBuf;

fn options_of(json: &str) -> PyResult<Options> {
    let v: serde_json::Value =
        serde_json::from_str(json).map_err(|e| PyValueError::new_err(format!("options: {e}")))?;
    Options::from_json(&v).map_err(PyValueError::new_err)
}

fn io_err(e: osteon::io::Error) -> PyErr {
    PyOSError::new_err(e.to_string())
}

fn summary_dict<'py>(
    py: Python<'py>,
    s: &ds::Summary,
) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
    let d = pyo3::types::PyDict::new(py);
    d.set_item("files", s.files)?;
    d.set_item("clips", s.clips)?;
    d.set_item("failed", s.failed)?;
    d.set_item("skipped", s.skipped)?;
    d.set_item("known", s.known)?;
    d.set_item("frames", s.frames)?;
    d.set_item("bytes", s.bytes)?;
    d.set_item("groups", s.groups)?;
    Ok(d)
}

/// The options as the store records them (JSON), checked.
#[pyfunction]
#[pyo3(signature = (features=None, fps=None, scale=None, units=None, window=None, stride=None, chunk_frames=4096, positions="replace", lenient=false))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn _dataset_options(
    features: Option<&str>,
    fps: Option<f64>,
    scale: Option<f64>,
    units: Option<&str>,
    window: Option<usize>,
    stride: Option<usize>,
    chunk_frames: usize,
    positions: &str,
    lenient: bool,
) -> PyResult<String> {
    let mut read = if lenient {
        ReadOptions::lenient()
    } else {
        ReadOptions::default()
    };
    read.positions = match positions {
        "replace" => PositionMode::Replace,
        "add" => PositionMode::Add,
        _ => {
            return Err(PyValueError::new_err(
                "positions must be \"replace\" or \"add\"",
            ))
        }
    };
    let o = Options::from_flags(
        features,
        fps,
        scale,
        units,
        window,
        stride,
        chunk_frames,
        read,
    )
    .map_err(PyValueError::new_err)?;
    Ok(o.to_json().to_string())
}

/// The files of folders, patterns and files, in the order the store takes them.
#[pyfunction]
pub(crate) fn _dataset_expand(inputs: Vec<PathBuf>) -> PyResult<Vec<String>> {
    ds::inputs::expand(&inputs)
        .map(|v| v.iter().map(|p| p.to_string_lossy().into_owned()).collect())
        .map_err(PyValueError::new_err)
}

/// The whole build on this machine's cores; `progress(files_done, files, bytes,
/// failed)` after each batch.
#[pyfunction]
#[pyo3(signature = (files, out, options, progress=None))]
pub(crate) fn _dataset_build<'py>(
    py: Python<'py>,
    files: Vec<PathBuf>,
    out: PathBuf,
    options: &str,
    progress: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
    let o = options_of(options)?;
    let s = py
        .detach(|| {
            ds::build(&files, &out, &o, &|p| {
                if let Some(f) = &progress {
                    Python::attach(|py| {
                        let _ = f.call1(py, (p.files, p.total, p.bytes, p.failed));
                    });
                }
            })
        })
        .map_err(io_err)?;
    summary_dict(py, &s)
}

/// A run of files scanned (hashed, parsed, resampled; no arrays computed): each file's
/// result as bytes, for the planner. `known`: hashes already stored (not parsed).
#[pyfunction]
#[pyo3(signature = (paths, options, known=None))]
pub(crate) fn _dataset_scan<'py>(
    py: Python<'py>,
    paths: Vec<PathBuf>,
    options: &str,
    known: Option<std::collections::HashSet<String>>,
) -> PyResult<Vec<Bound<'py, PyBytes>>> {
    let o = options_of(options)?;
    let known = known.unwrap_or_default();
    let results: Vec<Vec<u8>> = py.detach(|| {
        paths
            .iter()
            .map(|p| ds::file::read_file_with(p, &o, &|h| known.contains(h), false).to_bytes(false))
            .collect()
    });
    Ok(results.iter().map(|b| PyBytes::new(py, b)).collect())
}

fn json_of(s: &str) -> PyResult<serde_json::Value> {
    serde_json::from_str(s).map_err(|e| PyValueError::new_err(e.to_string()))
}

/// Recomputes a write task's clips from their files and writes its chunks; the
/// moments of the clips it starts (JSON).
#[pyfunction]
pub(crate) fn _dataset_write_task(
    py: Python<'_>,
    out: PathBuf,
    options: &str,
    task: &str,
) -> PyResult<String> {
    let o = options_of(options)?;
    let t = store::WriteTask::from_json(&json_of(task)?).map_err(PyValueError::new_err)?;
    let m = py
        .detach(|| store::write_task(&out, &o, &t))
        .map_err(io_err)?;
    Ok(store::moments_to_json(&m).to_string())
}

/// The plan of a store, fed the files' scans in file order (the Dask driver's side).
#[pyclass(module = "osteon.dataset")]
pub(crate) struct Planner {
    builder: store::Builder,
}

#[pymethods]
impl Planner {
    #[new]
    fn new(out: PathBuf, options: &str) -> PyResult<Planner> {
        let o = options_of(options)?;
        let builder = store::Builder::open(&out, &o).map_err(io_err)?;
        Ok(Planner { builder })
    }

    /// Hashes of the content already stored.
    fn known(&self) -> Vec<String> {
        self.builder
            .rows
            .iter()
            .filter(|r| r.status == ds::manifest::Status::Ok)
            .map(|r| r.hash.clone())
            .collect()
    }

    /// Takes a file's scan (bytes), in file order.
    fn add(&mut self, result: &[u8]) -> PyResult<()> {
        let r = FileResult::from_bytes(result).map_err(PyValueError::new_err)?;
        self.builder.add(&r);
        Ok(())
    }

    /// The chunks to write, as tasks (JSON) of at most `chunks_per_task` chunks.
    fn write_tasks(&self, chunks_per_task: usize) -> Vec<String> {
        self.builder
            .write_tasks(chunks_per_task)
            .iter()
            .map(|t| t.to_json().to_string())
            .collect()
    }

    /// The number of chunks this build writes.
    fn chunks(&self) -> usize {
        self.builder
            .write_tasks(usize::MAX)
            .iter()
            .map(|t| t.chunks.len())
            .sum()
    }

    /// Takes what a write task returned for its task.
    fn set_moments(&mut self, task: &str, moments: &str) -> PyResult<()> {
        let t = store::WriteTask::from_json(&json_of(task)?).map_err(PyValueError::new_err)?;
        let m = store::moments_from_json(&json_of(moments)?).map_err(PyValueError::new_err)?;
        let g = self
            .builder
            .groups
            .iter()
            .position(|g| g.id == t.extent.id)
            .ok_or_else(|| PyValueError::new_err("a task of no group of this plan"))?;
        for (index, ms) in m {
            self.builder.set_moments(g, index, ms);
        }
        Ok(())
    }

    /// Writes the metadata, statistics and manifest; the summary.
    fn finish<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
        let s = py.detach(|| self.builder.finish()).map_err(io_err)?;
        summary_dict(py, &s)
    }
}
