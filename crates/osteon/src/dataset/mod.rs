//! Corpora of capture files to training arrays: every clip's rotations (quaternions,
//! 6D, axis-angle, matrices), positions, velocities, root trajectory and foot
//! contacts, grouped by skeleton, in a Zarr store with a Parquet manifest.
//!
//! - [`inputs::expand`]: folders, patterns and files to a list, in a stable order;
//! - [`file::read_file`]: one file to its clips' arrays (what a worker does);
//! - [`store::Builder`]: the plan (groups, frames, repeated content, statistics,
//!   manifest), fed the files' results in order; [`store::write_chunks`]: the arrays;
//! - [`build`]: all of it on this machine's cores, a batch of files at a time, the
//!   chunks written as they fill (memory stays bounded by the batch and a chunk per
//!   array). The Python module's `osteon.dataset.build(client=...)` runs the same
//!   pieces on a Dask cluster.
//!
//! A file that fails is a manifest row with its error, never the end of the run.

pub mod arrays;
pub mod file;
pub mod inputs;
pub mod manifest;
pub mod stats;
pub mod store;
pub mod zarr;

pub use arrays::{ClipArrays, Feature};
pub use file::{read_file, FileResult};
pub use store::{Builder, Summary};

use crate::clip::PositionMode;
use crate::io::bvh::{Policy, ReadOptions};
use crate::io::Error;
use rayon::prelude::*;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// What positions are multiplied by.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Scale {
    Fixed(f64),
    /// From each skeleton's rest height ([`file::auto_units`]).
    Auto,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    pub features: Vec<Feature>,
    /// Resample every clip to this rate (from its own frame time).
    pub fps: Option<f64>,
    pub scale: Scale,
    /// Windows `(length, stride)` in frames, within clips.
    pub window: Option<(usize, usize)>,
    /// Frames a chunk.
    pub chunk_frames: usize,
    pub read: ReadOptions,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            features: Feature::DEFAULT.to_vec(),
            fps: None,
            scale: Scale::Fixed(1.0),
            window: None,
            chunk_frames: 4096,
            read: ReadOptions::default(),
        }
    }
}

impl Options {
    /// What the store records (and a resumed build must repeat).
    pub fn to_json(&self) -> Value {
        let features: Vec<&str> = self.features.iter().map(|f| f.name()).collect();
        json!({
            "features": features,
            "fps": self.fps,
            "scale": match self.scale { Scale::Fixed(s) => json!(s), Scale::Auto => json!("auto") },
            "window": self.window.map(|(w, s)| [w, s]),
            "chunk_frames": self.chunk_frames,
            "read": {
                "positions": policy_name(self.read.positions == PositionMode::Add, "add", "replace"),
                "extra_frames": policy_name(self.read.extra_frames == Policy::Error, "error", "warn"),
                "missing_frames": policy_name(self.read.missing_frames == Policy::Error, "error", "warn"),
                "duplicate_names": policy_name(self.read.duplicate_names == Policy::Error, "error", "warn"),
            },
        })
    }

    /// The inverse of [`Options::to_json`].
    pub fn from_json(v: &Value) -> Result<Options, String> {
        let features = v["features"]
            .as_array()
            .ok_or("no features")?
            .iter()
            .map(|f| f.as_str().unwrap_or(""))
            .collect::<Vec<_>>()
            .join(",");
        let read = &v["read"];
        let policy = |k: &str| match read[k].as_str() {
            Some("error") => Policy::Error,
            _ => Policy::Warn,
        };
        let o = Options {
            features: Feature::parse_list(&features)?,
            fps: v["fps"].as_f64(),
            scale: match &v["scale"] {
                Value::String(s) if s == "auto" => Scale::Auto,
                s => Scale::Fixed(s.as_f64().ok_or("scale: a number or \"auto\"")?),
            },
            window: v["window"].as_array().map(|w| {
                (
                    w[0].as_u64().unwrap_or(0) as usize,
                    w[1].as_u64().unwrap_or(0) as usize,
                )
            }),
            chunk_frames: v["chunk_frames"].as_u64().ok_or("no chunk_frames")? as usize,
            read: ReadOptions {
                positions: if read["positions"].as_str() == Some("add") {
                    PositionMode::Add
                } else {
                    PositionMode::Replace
                },
                extra_frames: policy("extra_frames"),
                missing_frames: policy("missing_frames"),
                duplicate_names: policy("duplicate_names"),
            },
        };
        o.validate()?;
        Ok(o)
    }

    /// The options as a user gives them: features by name (none: the defaults), a
    /// scale or units (`auto`, or one of [`file::unit_names`]; not both), windows with
    /// a stride (default: the window), checked.
    #[allow(clippy::too_many_arguments)]
    pub fn from_flags(
        features: Option<&str>,
        fps: Option<f64>,
        scale: Option<f64>,
        units: Option<&str>,
        window: Option<usize>,
        stride: Option<usize>,
        chunk_frames: usize,
        read: ReadOptions,
    ) -> Result<Options, String> {
        let features = match features {
            Some(f) => Feature::parse_list(f).map_err(|m| format!("features: {m}"))?,
            None => Feature::DEFAULT.to_vec(),
        };
        let scale = match (scale, units) {
            (Some(_), Some(_)) => return Err("give a scale or units, not both".into()),
            (Some(s), None) => Scale::Fixed(s),
            (None, Some("auto")) => Scale::Auto,
            (None, Some(u)) => Scale::Fixed(file::unit_scale(u).ok_or_else(|| {
                format!(
                    "units {u}: expected auto or one of {}",
                    file::unit_names().join(", ")
                )
            })?),
            (None, None) => Scale::Fixed(1.0),
        };
        if stride.is_some() && window.is_none() {
            return Err("a stride needs a window".into());
        }
        let o = Options {
            features,
            fps,
            scale,
            window: window.map(|w| (w, stride.unwrap_or(w))),
            chunk_frames,
            read,
        };
        o.validate()?;
        Ok(o)
    }

    /// Checks the values a user gives.
    pub fn validate(&self) -> Result<(), String> {
        if let Some(f) = self.fps {
            if !(f.is_finite() && f > 0.0) {
                return Err(format!("fps {f}: expected a positive number"));
            }
        }
        if let Scale::Fixed(s) = self.scale {
            if !(s.is_finite() && s > 0.0) {
                return Err(format!("scale {s}: expected a positive number"));
            }
        }
        if let Some((w, s)) = self.window {
            if w == 0 || s == 0 {
                return Err("window and stride: expected at least one frame".into());
            }
        }
        if self.chunk_frames == 0 {
            return Err("chunk frames: expected at least one".into());
        }
        if self.features.is_empty() {
            return Err("no features".into());
        }
        Ok(())
    }
}

fn policy_name(first: bool, a: &'static str, b: &'static str) -> &'static str {
    if first {
        a
    } else {
        b
    }
}

/// How far a build has gone.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress {
    pub files: usize,
    pub total: usize,
    pub bytes: u64,
    pub failed: usize,
}

/// Builds (or adds to) the store at `out` from `files`, on all cores.
pub fn build(
    files: &[PathBuf],
    out: &Path,
    options: &Options,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<Summary, Error> {
    options.validate().map_err(|m| Error::Invalid {
        path: out.to_path_buf(),
        message: m,
    })?;
    let mut b = Builder::open(out, options)?;
    let chunk = options.chunk_frames;
    // Per group: pieces not yet fully written, and chunks written so far.
    let mut pending: Vec<Vec<(u64, Arc<ClipArrays>)>> = Vec::new();
    let mut done: Vec<usize> = Vec::new();
    let batch = (rayon::current_num_threads() * 4).max(8);
    for part in files.chunks(batch) {
        let results: Vec<FileResult> = part
            .par_iter()
            .map(|p| read_file(p, options, &|h| b.is_known(h)))
            .collect();
        for r in results {
            let placed = b.add(&r);
            if let file::Outcome::Clips(clips) = r.outcome {
                for (p, c) in placed.iter().zip(clips) {
                    while pending.len() <= p.group {
                        done.push(b.first_chunk(pending.len()));
                        pending.push(Vec::new());
                    }
                    pending[p.group].push((p.start, Arc::new(c.arrays)));
                }
            }
        }
        flush(&b, &mut pending, &mut done, chunk, false)?;
        let s = &b.summary;
        progress(Progress {
            files: s.files,
            total: files.len(),
            bytes: s.bytes,
            failed: s.failed,
        });
    }
    flush(&b, &mut pending, &mut done, chunk, true)?;
    b.finish()
}

/// Writes the chunks whose frames are all known (`last`: the partial ones too), in
/// parallel, and drops the pieces no chunk still needs.
fn flush(
    b: &Builder,
    pending: &mut [Vec<(u64, Arc<ClipArrays>)>],
    done: &mut [usize],
    chunk: usize,
    last: bool,
) -> Result<(), Error> {
    let mut jobs = Vec::new();
    for g in 0..pending.len() {
        let total = b.groups[g].frames() as usize;
        let upto = if last {
            total.div_ceil(chunk)
        } else {
            total / chunk
        };
        for c in done[g]..upto {
            for &f in &b.options.features {
                jobs.push((g, c, f));
            }
        }
    }
    let extents: Vec<store::Extent> = b.groups.iter().map(store::Group::extent).collect();
    jobs.par_iter().try_for_each(|&(g, c, f)| {
        let (lo, hi) = ((c * chunk) as u64, ((c + 1) * chunk) as u64);
        let pieces: Vec<(u64, &ClipArrays)> = pending[g]
            .iter()
            .filter(|(s, a)| *s < hi && s + a.frames as u64 > lo)
            .map(|(s, a)| (*s, a.as_ref()))
            .collect();
        store::write_chunks(&b.out, &extents[g], &[f], chunk, c..c + 1, &pieces)
    })?;
    for (g, pieces) in pending.iter_mut().enumerate() {
        let total = b.groups[g].frames() as usize;
        done[g] = if last {
            total.div_ceil(chunk)
        } else {
            (total / chunk).max(done[g])
        };
        let keep_from = (done[g] * chunk) as u64;
        pieces.retain(|(s, a)| s + a.frames as u64 > keep_from);
    }
    Ok(())
}
