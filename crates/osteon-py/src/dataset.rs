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
    let features = match features {
        Some(f) => ds::Feature::parse_list(f).map_err(PyValueError::new_err)?,
        None => ds::Feature::DEFAULT.to_vec(),
    };
    let scale = match (scale, units) {
        (Some(_), Some(_)) => return Err(PyValueError::new_err("give scale or units, not both")),
        (Some(s), None) => ds::Scale::Fixed(s),
        (None, Some("auto")) => ds::Scale::Auto,
        (None, Some(u)) => ds::Scale::Fixed(ds::file::unit_scale(u).ok_or_else(|| {
            PyValueError::new_err(format!(
                "units {u:?}: expected \"auto\" or one of {}",
                ds::file::unit_names().join(", ")
            ))
        })?),
        (None, None) => ds::Scale::Fixed(1.0),
    };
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
    if stride.is_some() && window.is_none() {
        return Err(PyValueError::new_err("stride needs a window"));
    }
    let o = Options {
        features,
        fps,
        scale,
        window: window.map(|w| (w, stride.unwrap_or(w))),
        chunk_frames,
        read,
    };
    o.validate().map_err(PyValueError::new_err)?;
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

/// One file read into its clips' arrays, as bytes; `known`: hashes already stored
/// (such a file is hashed, not parsed).
#[pyfunction]
#[pyo3(signature = (path, options, known=None))]
pub(crate) fn _dataset_read_file<'py>(
    py: Python<'py>,
    path: PathBuf,
    options: &str,
    known: Option<std::collections::HashSet<String>>,
) -> PyResult<Bound<'py, PyBytes>> {
    let o = options_of(options)?;
    let known = known.unwrap_or_default();
    let bytes = py.detach(|| ds::read_file(&path, &o, &|h| known.contains(h)).to_bytes(true));
    Ok(PyBytes::new(py, &bytes))
}

/// A file result without its arrays (what the planner reads).
#[pyfunction]
pub(crate) fn _dataset_meta<'py>(py: Python<'py>, result: &[u8]) -> PyResult<Bound<'py, PyBytes>> {
    let r = FileResult::from_bytes(result).map_err(PyValueError::new_err)?;
    Ok(PyBytes::new(py, &r.to_bytes(false)))
}

/// Writes chunks `first..end` of a group (`extent`: id, joints, frames, stored) from
/// `pieces`: `(start frame, file result bytes, clip index in the file)`.
#[pyfunction]
#[allow(clippy::too_many_arguments)]
pub(crate) fn _dataset_write_chunks(
    py: Python<'_>,
    out: PathBuf,
    extent: (String, usize, u64, u64),
    options: &str,
    first: usize,
    end: usize,
    pieces: Vec<(u64, Vec<u8>, usize)>,
) -> PyResult<()> {
    let o = options_of(options)?;
    let (id, joints, frames, stored) = extent;
    let e = store::Extent {
        id,
        joints,
        frames,
        stored,
    };
    py.detach(|| {
        let mut arrays = Vec::new();
        for (start, bytes, k) in &pieces {
            let r = FileResult::from_bytes(bytes).map_err(PyValueError::new_err)?;
            let ds::file::Outcome::Clips(mut clips) = r.outcome else {
                return Err(PyValueError::new_err("a piece from a file without clips"));
            };
            if *k >= clips.len() {
                return Err(PyIndexError::new_err("clip index past the file's clips"));
            }
            arrays.push((*start, clips.swap_remove(*k).arrays));
        }
        let pieces: Vec<(u64, &ds::ClipArrays)> = arrays.iter().map(|(s, a)| (*s, a)).collect();
        store::write_chunks(&out, &e, &o.features, o.chunk_frames, first..end, &pieces)
            .map_err(io_err)
    })
}

/// The plan of a store, fed file results in file order (the Dask driver's side).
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

    /// Takes a file's result (bytes, arrays not needed); returns where each of its
    /// clips goes: `(group, start frame, frames)`.
    fn add(&mut self, result: &[u8]) -> PyResult<Vec<(usize, u64, usize)>> {
        let r = FileResult::from_bytes(result).map_err(PyValueError::new_err)?;
        Ok(self
            .builder
            .add(&r)
            .iter()
            .map(|p| (p.group, p.start, p.frames))
            .collect())
    }

    /// Per group: `(id, joints, frames, stored, first chunk to write)`.
    fn groups(&self) -> Vec<(String, usize, u64, u64, usize)> {
        (0..self.builder.groups.len())
            .map(|g| {
                let e = self.builder.groups[g].extent();
                (
                    e.id,
                    e.joints,
                    e.frames,
                    e.stored,
                    self.builder.first_chunk(g),
                )
            })
            .collect()
    }

    /// Writes the metadata, statistics and manifest; the summary.
    fn finish<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
        let s = py.detach(|| self.builder.finish()).map_err(io_err)?;
        summary_dict(py, &s)
    }
}
