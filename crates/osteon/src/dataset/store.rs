//! The store a corpus becomes, and the one planner both ways of building it use.
//!
//! The planner ([`Builder`]) takes the files' results in file order, without their
//! arrays: it groups clips by skeleton, gives each clip its frames in its group
//! (`offsets`), drops repeated content, merges the statistics, and writes the
//! metadata and the manifest at the end. The arrays are written chunk by chunk by
//! [`write_chunks`], from the pieces of the clips a chunk covers: in one process as
//! chunks fill up, on a cluster a range of chunks per task. Every chunk is computed
//! from the same values by the same code, so both stores are the same bytes.
//!
//! Layout (Zarr v2): `.zattrs` of the root: the options and the group ids;
//! `groups/<id>`: attributes `joints`, `parents`, `offsets` (rest offsets), `files`,
//! `animations` and `fps` (per clip); arrays `offsets` (int64, clips + 1), one per
//! feature (frames first, chunks of whole frames), `windows` (int64 start frames,
//! when windows were asked), `stats/<feature>/mean` and `std` (float64, one frame's
//! shape; attribute `frames`); `manifest.parquet`.

use super::arrays::{ClipArrays, Feature};
use super::file::{FileResult, Outcome};
use super::manifest::{self, Row, Status};
use super::stats::Moments;
use super::zarr::{self, ArrayMeta, Dtype};
use super::Options;
use crate::io::Error;
use serde_json::{json, Value};
use sha2::{Digest, Sha256};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// The clips of one skeleton.
#[derive(Debug, Clone, PartialEq)]
pub struct Group {
    pub id: String,
    pub names: Vec<String>,
    pub parents: Vec<i32>,
    pub offsets: Vec<[f32; 3]>,
    pub files: Vec<String>,
    pub animations: Vec<Option<String>>,
    pub fps: Vec<f64>,
    /// Clip `c` is frames `starts[c]..starts[c + 1]`.
    pub starts: Vec<u64>,
    /// Frames already in the store when it was opened (a resumed build).
    pub stored: u64,
    /// The moments of the clips stored before this build, merged.
    pub moments: ClipMoments,
    /// Each clip this build adds: its moments (once computed) and where it comes from.
    pub new_moments: Vec<Option<ClipMoments>>,
    pub sources: Vec<ClipSource>,
    pub windows: Vec<i64>,
}

/// A clip's moments, one per feature.
pub type ClipMoments = Vec<(Feature, Moments)>;

/// Where a clip comes from: its file (and the file's hash when it was planned), its
/// place among the file's clips, its index and first frame in its group.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ClipSource {
    pub file: PathBuf,
    pub hash: String,
    pub clip: usize,
    pub index: usize,
    pub start: u64,
    pub frames: usize,
}

/// A range of one group's chunks and the clips it covers: what one cluster task
/// recomputes from the files and writes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct WriteTask {
    pub extent: Extent,
    pub chunks: std::ops::Range<usize>,
    pub clips: Vec<ClipSource>,
}

impl Group {
    pub fn frames(&self) -> u64 {
        *self.starts.last().expect("starts begin with 0")
    }

    /// Offsets equal within a ten-thousandth of the longest bone.
    fn tolerance(offsets: &[[f32; 3]]) -> f32 {
        let longest = offsets
            .iter()
            .map(|o| (o[0] * o[0] + o[1] * o[1] + o[2] * o[2]).sqrt())
            .fold(0.0f32, f32::max);
        1e-4 * longest.max(1e-6)
    }

    fn holds(&self, names: &[String], parents: &[i32], offsets: &[[f32; 3]]) -> bool {
        let tol = Self::tolerance(&self.offsets);
        self.names == names
            && self.parents == parents
            && self
                .offsets
                .iter()
                .zip(offsets)
                .all(|(a, b)| (0..3).all(|k| (a[k] - b[k]).abs() <= tol))
    }

    fn path(out: &Path, id: &str) -> PathBuf {
        out.join("groups").join(id)
    }

    pub fn extent(&self) -> Extent {
        Extent {
            id: self.id.clone(),
            joints: self.names.len(),
            frames: self.frames(),
            stored: self.stored,
        }
    }
}

/// What writing a group's chunks needs to know of it (the rest stays with the
/// planner): its id, joints, frames after this build, frames stored before it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Extent {
    pub id: String,
    pub joints: usize,
    pub frames: u64,
    pub stored: u64,
}

impl Extent {
    /// The array of `feature` holding `rows` frames.
    pub fn array(&self, out: &Path, feature: Feature, rows: u64, chunk: usize) -> ArrayMeta {
        ArrayMeta {
            path: Group::path(out, &self.id).join(feature.name()),
            dtype: feature.dtype(),
            rows: rows as usize,
            row_shape: feature.row_shape(self.joints),
            chunk_rows: chunk,
            dims: feature.dims(),
        }
    }
}

/// Where a clip's frames go.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Placement {
    /// Index into [`Builder::groups`].
    pub group: usize,
    pub start: u64,
    pub frames: usize,
}

/// What a build did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Summary {
    pub files: usize,
    pub clips: usize,
    pub failed: usize,
    pub skipped: usize,
    /// Files already in the store (a resumed build).
    pub known: usize,
    pub frames: u64,
    pub bytes: u64,
    pub groups: usize,
}

pub struct Builder {
    pub out: PathBuf,
    pub options: Options,
    pub groups: Vec<Group>,
    pub rows: Vec<Row>,
    /// Each stored content's clips, `(group index, clip)`.
    known: HashMap<String, Vec<(usize, i64)>>,
    /// Rows of files that failed in an earlier build, by file.
    retry: HashMap<String, usize>,
    /// Rows to drop at the end (failures read since).
    dropped: Vec<usize>,
    pub summary: Summary,
}

fn invalid(path: &Path, message: impl Into<String>) -> Error {
    Error::Invalid {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

impl Builder {
    /// A new store at `out`, or the one there to add to (a resumed build: its files are
    /// known by their hashes). A folder that is neither empty nor a store is refused.
    pub fn open(out: &Path, options: &Options) -> Result<Builder, Error> {
        let mut b = Builder {
            out: out.to_path_buf(),
            options: options.clone(),
            groups: Vec::new(),
            rows: Vec::new(),
            known: HashMap::new(),
            retry: HashMap::new(),
            dropped: Vec::new(),
            summary: Summary::default(),
        };
        let manifest = out.join("manifest.parquet");
        if manifest.is_file() {
            b.resume(&manifest)?;
            return Ok(b);
        }
        if out.exists() {
            let is_store = out.join(".zgroup").is_file();
            let empty = out.is_dir()
                && std::fs::read_dir(out)
                    .map_err(|e| Error::io(out, e))?
                    .next()
                    .is_none();
            if !out.is_dir() || !(is_store || empty) {
                return Err(invalid(
                    out,
                    "exists and is not a dataset (no .zgroup): choose a new output",
                ));
            }
            // A store whose first build stopped before its manifest: nothing in it counts.
            std::fs::remove_dir_all(out).map_err(|e| Error::io(out, e))?;
        }
        std::fs::create_dir_all(out.join("groups")).map_err(|e| Error::io(out, e))?;
        zarr::write_group(out, &json!({}))?;
        Ok(b)
    }

    fn resume(&mut self, manifest: &Path) -> Result<(), Error> {
        let out = self.out.clone();
        let attrs = zarr::read_attrs(&out)?;
        let options = self.options.to_json();
        if attrs.get("options") != Some(&options) {
            return Err(invalid(
                &out,
                format!(
                    "built with other options ({}); these are {options}: use the same ones or a new output",
                    attrs.get("options").unwrap_or(&Value::Null)
                ),
            ));
        }
        let ids = attrs["groups"]
            .as_array()
            .ok_or_else(|| invalid(&out, "no group list in .zattrs"))?;
        for id in ids {
            let id = id
                .as_str()
                .ok_or_else(|| invalid(&out, "a group id that is no string"))?;
            self.groups.push(self.read_group(id)?);
        }
        let index: HashMap<String, usize> = self
            .groups
            .iter()
            .enumerate()
            .map(|(i, g)| (g.id.clone(), i))
            .collect();
        for r in manifest::read(manifest)? {
            if r.status == Status::Failed {
                // Tried again if given again: its row stays in place until then.
                self.retry.insert(r.file.clone(), self.rows.len());
                self.rows.push(r);
                continue;
            }
            if let (Some(g), Some(c)) = (r.group.as_ref().and_then(|g| index.get(g)), r.clip) {
                let e = self.known.entry(r.hash.clone()).or_default();
                if r.status == Status::Ok {
                    e.push((*g, c));
                }
            }
            self.rows.push(r);
        }
        Ok(())
    }

    fn read_group(&self, id: &str) -> Result<Group, Error> {
        let path = Group::path(&self.out, id);
        let a = zarr::read_attrs(&path)?;
        let strs = |k: &str| -> Vec<String> {
            a[k].as_array()
                .map(|v| {
                    v.iter()
                        .map(|s| s.as_str().unwrap_or("").to_string())
                        .collect()
                })
                .unwrap_or_default()
        };
        let starts: Vec<u64> =
            bytemuck::cast_slice::<u8, i64>(&ArrayMeta::read(&path.join("offsets"))?.read_all()?)
                .iter()
                .map(|&x| x as u64)
                .collect();
        let mut g = Group {
            id: id.to_string(),
            names: strs("joints"),
            parents: a["parents"]
                .as_array()
                .map(|v| v.iter().map(|p| p.as_i64().unwrap_or(-1) as i32).collect())
                .unwrap_or_default(),
            offsets: a["offsets"]
                .as_array()
                .map(|v| {
                    v.iter()
                        .map(|o| {
                            let f = |k: usize| o[k].as_f64().unwrap_or(0.0) as f32;
                            [f(0), f(1), f(2)]
                        })
                        .collect()
                })
                .unwrap_or_default(),
            files: strs("files"),
            animations: a["animations"]
                .as_array()
                .map(|v| v.iter().map(|s| s.as_str().map(str::to_string)).collect())
                .unwrap_or_default(),
            fps: a["fps"]
                .as_array()
                .map(|v| v.iter().filter_map(Value::as_f64).collect())
                .unwrap_or_default(),
            stored: *starts.last().unwrap_or(&0),
            starts,
            moments: Vec::new(),
            new_moments: Vec::new(),
            sources: Vec::new(),
            windows: Vec::new(),
        };
        if g.starts.len() != g.files.len() + 1 || g.names.len() != g.parents.len() {
            return Err(invalid(&path, "offsets, files and joints do not agree"));
        }
        for &f in &self.options.features {
            let s = path.join("stats").join(f.name());
            let read = |k: &str| -> Result<Vec<f64>, Error> {
                Ok(bytemuck::pod_collect_to_vec(
                    &ArrayMeta::read(&s.join(k))?.read_all()?,
                ))
            };
            let n = zarr::read_attrs(&s)?["frames"].as_u64().unwrap_or(0);
            g.moments
                .push((f, Moments::from_stored(n, read("mean")?, &read("std")?)));
        }
        if self.options.window.is_some() {
            g.windows =
                bytemuck::pod_collect_to_vec(&ArrayMeta::read(&path.join("windows"))?.read_all()?);
        }
        Ok(g)
    }

    /// Whether content with this hash is already stored.
    pub fn is_known(&self, hash: &str) -> bool {
        self.known.contains_key(hash)
    }

    fn group_for(&mut self, names: &[String], parents: &[i32], offsets: &[[f32; 3]]) -> usize {
        if let Some(i) = self
            .groups
            .iter()
            .position(|g| g.holds(names, parents, offsets))
        {
            return i;
        }
        let mut h = Sha256::new();
        for (n, p) in names.iter().zip(parents) {
            h.update(n.as_bytes());
            h.update([0]);
            h.update(p.to_le_bytes());
        }
        for o in offsets.iter().flatten() {
            // Hundred-thousandths of the file's unit: a scaled copy has another id.
            h.update(((*o as f64 * 1e5).round() as i64).to_le_bytes());
        }
        let hex: String = h.finalize()[..8]
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect();
        let mut id = hex.clone();
        let mut k = 2;
        while self.groups.iter().any(|g| g.id == id) {
            id = format!("{hex}-{k}");
            k += 1;
        }
        self.groups.push(Group {
            id,
            names: names.to_vec(),
            parents: parents.to_vec(),
            offsets: offsets.to_vec(),
            files: Vec::new(),
            animations: Vec::new(),
            fps: Vec::new(),
            starts: vec![0],
            stored: 0,
            moments: Vec::new(),
            new_moments: Vec::new(),
            sources: Vec::new(),
            windows: Vec::new(),
        });
        self.groups.len() - 1
    }

    /// Takes a file's result (in file order; arrays not needed): its manifest rows, and
    /// where each of its clips goes (none for a failure or repeated content).
    pub fn add(&mut self, r: &FileResult) -> Vec<Placement> {
        self.summary.files += 1;
        self.summary.bytes += r.bytes;
        let earlier = self.retry.remove(&r.file);
        let clips = match &r.outcome {
            Outcome::Failed(e) => {
                self.summary.failed += 1;
                let row = Row::failed(r.file.clone(), r.hash.clone(), e.message.clone(), e.at);
                match earlier {
                    Some(i) => self.rows[i] = row,
                    None => self.rows.push(row),
                }
                return Vec::new();
            }
            Outcome::Known => {
                self.dropped.extend(earlier);
                // The same path stored before (a resumed build), or another copy.
                if self
                    .rows
                    .iter()
                    .any(|row| row.file == r.file && row.hash == r.hash)
                {
                    self.summary.known += 1;
                } else {
                    self.skipped(r);
                }
                return Vec::new();
            }
            Outcome::Clips(c) => c,
        };
        self.dropped.extend(earlier);
        if self.known.contains_key(&r.hash) {
            self.skipped(r);
            return Vec::new();
        }
        let mut placed = Vec::new();
        let mut first = Vec::new();
        for c in clips {
            let gi = self.group_for(&c.names, &c.parents, &c.offsets);
            let g = &mut self.groups[gi];
            let clip = g.files.len() as i64;
            let start = g.frames();
            let frames = c.arrays.frames;
            g.files.push(r.file.clone());
            g.animations.push(c.animation.clone());
            g.fps.push(c.fps);
            g.starts.push(start + frames as u64);
            // A scan brings no moments: the task that writes the clip's first frames
            // reports them (set_moments).
            g.new_moments
                .push((!c.arrays.moments.is_empty()).then(|| c.arrays.moments.clone()));
            g.sources.push(ClipSource {
                file: PathBuf::from(&r.file),
                hash: r.hash.clone(),
                clip: placed.len(),
                index: clip as usize,
                start,
                frames,
            });
            if let Some((w, s)) = self.options.window {
                let mut k = 0;
                while k + w <= frames {
                    g.windows.push((start + k as u64) as i64);
                    k += s;
                }
            }
            self.rows.push(Row {
                file: r.file.clone(),
                hash: r.hash.clone(),
                group: Some(g.id.clone()),
                clip: Some(clip),
                animation: c.animation.clone(),
                frames: Some(frames as i64),
                fps: Some(c.fps),
                duration: Some(c.duration),
                scale: Some(c.scale),
                units: c.units.clone(),
                status: Status::Ok,
                error: None,
                line: None,
                column: None,
                warnings: (!c.warnings.is_empty()).then(|| c.warnings.join("\n")),
            });
            self.summary.clips += 1;
            self.summary.frames += frames as u64;
            first.push((gi, clip));
            placed.push(Placement {
                group: gi,
                start,
                frames,
            });
        }
        self.known.insert(r.hash.clone(), first);
        placed
    }

    /// Rows for content stored before, naming the clips that hold it.
    /// (Whether the copy was parsed or not: the row is the first's, so that a build
    /// on a cluster, where it was, writes the same manifest.)
    fn skipped(&mut self, r: &FileResult) {
        self.summary.skipped += 1;
        let first = self.known.get(&r.hash).cloned().unwrap_or_default();
        for &(g, c) in &first {
            let id = &self.groups[g].id;
            let Some(origin) = self.rows.iter().find(|row| {
                row.status == Status::Ok && row.group.as_ref() == Some(id) && row.clip == Some(c)
            }) else {
                continue;
            };
            let row = Row {
                file: r.file.clone(),
                status: Status::Skipped,
                error: Some(format!("the same content as {} (clip {c})", origin.file)),
                warnings: None,
                ..origin.clone()
            };
            self.rows.push(row);
        }
    }

    /// The first chunk of group `g` this build writes: the one holding the first frame
    /// it adds (rewritten with the stored frames it already holds).
    pub fn first_chunk(&self, g: usize) -> usize {
        (self.groups[g].stored / self.options.chunk_frames as u64) as usize
    }

    /// The moments of clip `index` of group `g`, computed by a task.
    pub fn set_moments(&mut self, g: usize, index: usize, moments: ClipMoments) {
        let grp = &mut self.groups[g];
        let first_new = grp.files.len() - grp.new_moments.len();
        if let Some(slot) = index
            .checked_sub(first_new)
            .and_then(|i| grp.new_moments.get_mut(i))
        {
            *slot = Some(moments);
        }
    }

    /// The chunks this build writes, as tasks of at most `chunks_per_task` chunks of
    /// one group each, with the clips each covers.
    pub fn write_tasks(&self, chunks_per_task: usize) -> Vec<WriteTask> {
        let k = self.options.chunk_frames as u64;
        let mut tasks = Vec::new();
        for (g, grp) in self.groups.iter().enumerate() {
            let end = grp.frames().div_ceil(k) as usize;
            let mut c = self.first_chunk(g);
            while c < end {
                let c1 = (c + chunks_per_task.max(1)).min(end);
                let (lo, hi) = (c as u64 * k, c1 as u64 * k);
                let clips = grp
                    .sources
                    .iter()
                    .filter(|s| s.start < hi && s.start + s.frames as u64 > lo)
                    .cloned()
                    .collect();
                tasks.push(WriteTask {
                    extent: grp.extent(),
                    chunks: c..c1,
                    clips,
                });
                c = c1;
            }
        }
        tasks
    }

    /// Writes everything but the arrays' chunks: arrays' metadata, groups' attributes,
    /// offsets, windows, statistics, the root's attributes, and the manifest last (a
    /// store without it is an unfinished first build); first removes what killed
    /// writers left behind.
    pub fn finish(&mut self) -> Result<Summary, Error> {
        let out = self.out.clone();
        // Every write task is done: a writer killed midway (a Dask worker, its task
        // then retried elsewhere) left the temporary file of the chunk it was writing.
        crate::io::atomic::remove_leftovers(&out).map_err(|e| Error::io(&out, e))?;
        let chunk = self.options.chunk_frames;
        // The statistics: the stored ones, then each new clip's, in clip order (the
        // same bits whichever process computed which clip).
        for g in &mut self.groups {
            for (i, m) in g.new_moments.iter().enumerate() {
                let m = m.as_ref().ok_or_else(|| {
                    invalid(
                        &out,
                        format!(
                            "group {}: no statistics for clip {}",
                            g.id,
                            g.files.len() - g.new_moments.len() + i
                        ),
                    )
                })?;
                if g.moments.is_empty() {
                    g.moments = m
                        .iter()
                        .map(|(f, x)| (*f, Moments::empty(x.mean.len())))
                        .collect();
                }
                for ((_, total), (_, x)) in g.moments.iter_mut().zip(m) {
                    total.merge(x);
                }
            }
            g.new_moments.clear();
        }
        for g in &self.groups {
            let path = Group::path(&out, &g.id);
            let offsets: Vec<[f32; 3]> = g.offsets.clone();
            zarr::write_group(
                &path,
                &json!({
                    "joints": g.names, "parents": g.parents,
                    "offsets": offsets.iter().map(|o| o.iter().map(|&x| x as f64).collect::<Vec<f64>>()).collect::<Vec<_>>(),
                    "files": g.files, "animations": g.animations, "fps": g.fps,
                }),
            )?;
            for &f in &self.options.features {
                g.extent()
                    .array(&out, f, g.frames(), chunk)
                    .write(&json!({}))?;
            }
            let starts: Vec<i64> = g.starts.iter().map(|&s| s as i64).collect();
            small_array(
                &path.join("offsets"),
                Dtype::I64,
                &[],
                "clip_bound",
                bytemuck::cast_slice(&starts),
            )?;
            if let Some((w, s)) = self.options.window {
                let meta = ArrayMeta {
                    path: path.join("windows"),
                    dtype: Dtype::I64,
                    rows: g.windows.len(),
                    row_shape: vec![],
                    chunk_rows: 65536,
                    dims: vec!["window".into()],
                };
                zarr::write_array(
                    &meta,
                    &json!({"window": w, "stride": s}),
                    bytemuck::cast_slice(&g.windows),
                )?;
            }
            zarr::write_group(&path.join("stats"), &json!({}))?;
            for (f, m) in &g.moments {
                let s = path.join("stats").join(f.name());
                zarr::write_group(&s, &json!({"frames": m.n}))?;
                let shape = f.row_shape(g.names.len());
                let mut dims = f.dims();
                dims.remove(0);
                for (k, v) in [("mean", m.mean.clone()), ("std", m.std())] {
                    let meta = ArrayMeta {
                        path: s.join(k),
                        dtype: Dtype::F64,
                        rows: shape[0],
                        row_shape: shape[1..].to_vec(),
                        chunk_rows: shape[0],
                        dims: dims.clone(),
                    };
                    zarr::write_array(&meta, &json!({}), bytemuck::cast_slice(&v))?;
                }
            }
        }
        zarr::write_group(&out.join("groups"), &json!({}))?;
        let ids: Vec<&str> = self.groups.iter().map(|g| g.id.as_str()).collect();
        zarr::write_group(
            &out,
            &json!({"osteon": env!("CARGO_PKG_VERSION"), "options": self.options.to_json(), "groups": ids}),
        )?;
        let mut dropped = std::mem::take(&mut self.dropped);
        dropped.sort_unstable();
        for i in dropped.into_iter().rev() {
            self.rows.remove(i);
        }
        zarr::sync(&out)?;
        let bytes = manifest::to_parquet(&self.rows);
        crate::io::atomic::write_atomic(&out.join("manifest.parquet"), |w| w.write_all(&bytes))?;
        self.summary.groups = self.groups.len();
        Ok(self.summary.clone())
    }
}

/// A one-dimensional array in one chunk.
fn small_array(
    path: &Path,
    dtype: Dtype,
    shape: &[usize],
    dim: &str,
    data: &[u8],
) -> Result<(), Error> {
    let rows = data.len() / (dtype.size() * shape.iter().product::<usize>());
    let meta = ArrayMeta {
        path: path.to_path_buf(),
        dtype,
        rows,
        row_shape: shape.to_vec(),
        chunk_rows: rows.max(1),
        dims: vec![dim.to_string()],
    };
    zarr::write_array(&meta, &json!({}), data)
}

/// Writes chunks `chunks` of every feature of `group` (which will hold `total` frames,
/// `stored` of them in the store before this build) from `pieces`: each a clip's
/// arrays and its first frame in the group. A chunk is whole: the pieces (and the
/// stored frames) must cover its frames.
pub fn write_chunks(
    out: &Path,
    group: &Extent,
    features: &[Feature],
    chunk: usize,
    chunks: std::ops::Range<usize>,
    pieces: &[(u64, &ClipArrays)],
) -> Result<(), Error> {
    let total = group.frames;
    for &f in features {
        let meta = group.array(out, f, total, chunk);
        let old = group.array(out, f, group.stored, chunk);
        let row = meta.row_bytes();
        for c in chunks.clone() {
            let lo = (c * chunk) as u64;
            let hi = (lo + chunk as u64).min(total);
            if lo >= hi {
                continue;
            }
            // The chunk's rows in order: the stored ones, then the pieces'.
            let old_rows = if lo < group.stored {
                old.read_chunk(c)?
            } else {
                Vec::new()
            };
            let mut parts: Vec<(u64, &[u8])> = Vec::new();
            if !old_rows.is_empty() {
                parts.push((lo, &old_rows));
            }
            for &(start, arrays) in pieces {
                let end = start + arrays.frames as u64;
                let (a, b) = (start.max(lo), end.min(hi));
                if a >= b {
                    continue;
                }
                let src = arrays
                    .bytes(f)
                    .ok_or_else(|| invalid(&meta.path, format!("a piece without {}", f.name())))?;
                let from = (a - start) as usize * row;
                let to = (b - start) as usize * row;
                parts.push((a, &src[from..to]));
            }
            parts.sort_by_key(|p| p.0);
            // Consecutive and complete: each part starts where the one before ended.
            let mut next = lo;
            for &(a, p) in &parts {
                if a != next {
                    break;
                }
                next += (p.len() / row.max(1)) as u64;
            }
            if next != hi {
                return Err(invalid(
                    &meta.path,
                    format!("chunk {c}: frames {lo} to {hi} not all given (up to {next})"),
                ));
            }
            let parts: Vec<&[u8]> = parts.iter().map(|p| p.1).collect();
            meta.write_chunk_parts(c, &parts)?;
        }
    }
    Ok(())
}

/// Recomputes the clips of `task` from their files and writes its chunks; returns the
/// moments of the clips whose first frame it holds, `(index in the group, moments)`.
/// A file whose bytes changed since the plan is an error (the plan would not hold).
pub fn write_task(
    out: &Path,
    options: &Options,
    task: &WriteTask,
) -> Result<Vec<(usize, ClipMoments)>, Error> {
    let k = options.chunk_frames as u64;
    let (lo, hi) = (task.chunks.start as u64 * k, task.chunks.end as u64 * k);
    let mut arrays: Vec<(u64, ClipArrays)> = Vec::new();
    let mut moments = Vec::new();
    let mut done: Vec<&Path> = Vec::new();
    for s in &task.clips {
        if done.contains(&s.file.as_path()) {
            continue;
        }
        done.push(&s.file);
        let r = super::file::read_file(&s.file, options, &|_| false);
        if r.hash != s.hash {
            return Err(invalid(
                &s.file,
                "changed since the build read it first: build again",
            ));
        }
        let Outcome::Clips(mut clips) = r.outcome else {
            return Err(invalid(&s.file, "read before, unreadable now"));
        };
        for t in task.clips.iter().filter(|t| t.file == s.file) {
            let Some(c) = clips.get_mut(t.clip) else {
                return Err(invalid(&t.file, "fewer clips than when it was read first"));
            };
            let c = std::mem::replace(&mut c.arrays, ClipArrays::none(0, 0));
            if c.frames != t.frames {
                return Err(invalid(
                    &t.file,
                    "another number of frames than when it was read first",
                ));
            }
            if t.start >= lo && t.start < hi {
                moments.push((t.index, c.moments.clone()));
            }
            arrays.push((t.start, c));
        }
    }
    let pieces: Vec<(u64, &ClipArrays)> = arrays.iter().map(|(s, a)| (*s, a)).collect();
    write_chunks(
        out,
        &task.extent,
        &options.features,
        options.chunk_frames,
        task.chunks.clone(),
        &pieces,
    )?;
    Ok(moments)
}

impl WriteTask {
    /// The task as JSON (what a cluster task receives).
    pub fn to_json(&self) -> Value {
        let e = &self.extent;
        json!({
            "extent": [e.id, e.joints, e.frames, e.stored],
            "chunks": [self.chunks.start, self.chunks.end],
            "clips": self.clips.iter().map(|c| json!([c.file.to_string_lossy(), c.hash, c.clip, c.index, c.start, c.frames])).collect::<Vec<_>>(),
        })
    }

    pub fn from_json(v: &Value) -> Result<WriteTask, String> {
        let bad = || "not a dataset write task".to_string();
        let u = |x: &Value| x.as_u64().ok_or_else(bad);
        let e = v["extent"].as_array().ok_or_else(bad)?;
        let c = v["chunks"].as_array().ok_or_else(bad)?;
        let clips = v["clips"]
            .as_array()
            .ok_or_else(bad)?
            .iter()
            .map(|c| {
                Ok(ClipSource {
                    file: PathBuf::from(c[0].as_str().ok_or_else(bad)?),
                    hash: c[1].as_str().ok_or_else(bad)?.to_string(),
                    clip: u(&c[2])? as usize,
                    index: u(&c[3])? as usize,
                    start: u(&c[4])?,
                    frames: u(&c[5])? as usize,
                })
            })
            .collect::<Result<Vec<_>, String>>()?;
        Ok(WriteTask {
            extent: Extent {
                id: e[0].as_str().ok_or_else(bad)?.to_string(),
                joints: u(&e[1])? as usize,
                frames: u(&e[2])?,
                stored: u(&e[3])?,
            },
            chunks: u(&c[0])? as usize..u(&c[1])? as usize,
            clips,
        })
    }
}

/// Clips' moments as JSON, `[[index in the group, moments], ...]`.
pub fn moments_to_json(m: &[(usize, ClipMoments)]) -> Value {
    Value::Array(
        m.iter()
            .map(|(i, ms)| json!([i, super::arrays::moments_to_json(ms)]))
            .collect(),
    )
}

pub fn moments_from_json(v: &Value) -> Result<Vec<(usize, ClipMoments)>, String> {
    let bad = || "not dataset moments".to_string();
    v.as_array()
        .ok_or_else(bad)?
        .iter()
        .map(|e| {
            let ms = super::arrays::moments_from_json(&e[1])?;
            Ok((e[0].as_u64().ok_or_else(bad)? as usize, ms))
        })
        .collect()
}
