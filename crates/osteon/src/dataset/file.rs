//! One file of a corpus read into its clips' arrays: the work a worker does. The
//! result travels between processes as bytes ([`FileResult::to_bytes`]): a JSON head
//! (f64 values in the shortest form that reads back the same bits) and the arrays'
//! bytes after it.

use super::arrays::{ClipArrays, Feature, Values};
use super::Options;
use crate::clip::Clip;
use crate::io::bvh::parse_bvh;
use crate::io::gltf::{parse_gltf, ReadError};
use crate::skeleton::Skeleton;
use serde_json::{json, Value};
use sha2::{Digest, Sha256};
use std::path::Path;

/// Why a file gave nothing: the message, and where in the file when the format has
/// lines (line, column from 1).
#[derive(Debug, Clone, PartialEq)]
pub struct FileError {
    pub message: String,
    pub at: Option<(usize, usize)>,
}

/// A clip of a file, with its arrays.
#[derive(Debug, Clone, PartialEq)]
pub struct ClipResult {
    /// The glTF animation's name (BVH files have one clip and no name).
    pub animation: Option<String>,
    pub names: Vec<String>,
    pub parents: Vec<i32>,
    /// Rest offsets of the joints (after scaling), `[x, y, z]` each.
    pub offsets: Vec<[f32; 3]>,
    pub fps: f64,
    pub duration: f64,
    pub scale: f64,
    pub units: Option<String>,
    pub warnings: Vec<String>,
    pub arrays: ClipArrays,
}

#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    Clips(Vec<ClipResult>),
    Failed(FileError),
    /// Its hash was already in the dataset: not read.
    Known,
}

#[derive(Debug, Clone, PartialEq)]
pub struct FileResult {
    pub file: String,
    /// SHA-256 of the bytes, hex.
    pub hash: String,
    pub bytes: u64,
    pub outcome: Outcome,
}

/// Units `--units auto` chooses among, by the scale to metres: the one that makes the
/// rest pose's height nearest a person's 1.7 m (in ratio).
const UNITS: [(&str, f64); 7] = [
    ("m", 1.0),
    ("dm", 0.1),
    ("cm", 0.01),
    ("mm", 0.001),
    ("in", 0.0254),
    ("ft", 0.3048),
    // The CMU database's BVH conversions: 1/0.45 inch (its ASF length unit).
    ("cmu", 0.0254 / 0.45),
];

/// The scale to metres of a unit named as [`UNITS`] names them.
pub fn unit_scale(name: &str) -> Option<f64> {
    UNITS.iter().find(|u| u.0 == name).map(|u| u.1)
}

pub fn unit_names() -> Vec<&'static str> {
    UNITS.iter().map(|u| u.0).collect()
}

/// The unit and scale to metres for a skeleton of rest height `h`.
pub fn auto_units(h: f64) -> (&'static str, f64) {
    let miss = |s: f64| (h * s / 1.7).ln().abs();
    UNITS
        .iter()
        .copied()
        .min_by(|a, b| miss(a.1).total_cmp(&miss(b.1)))
        .expect("units listed")
}

fn rest_height(sk: &Skeleton) -> f64 {
    let p = crate::rig::rest_positions(sk);
    let lo = p.iter().map(|v| v.y).fold(f32::INFINITY, f32::min);
    let hi = p.iter().map(|v| v.y).fold(f32::NEG_INFINITY, f32::max);
    let h = (hi - lo) as f64;
    if h > 1e-9 {
        h
    } else {
        crate::rig::rest_size(sk) as f64
    }
}

/// Reads `path` and computes its clips' arrays; `known` says whether a hash is
/// already stored (the file is then not parsed).
pub fn read_file(path: &Path, options: &Options, known: &dyn Fn(&str) -> bool) -> FileResult {
    read_file_with(path, options, known, true)
}

/// [`read_file`], the arrays computed or not (`compute: false`: a scan, what the
/// planner needs: hash, skeleton, frames, warnings).
pub fn read_file_with(
    path: &Path,
    options: &Options,
    known: &dyn Fn(&str) -> bool,
    compute: bool,
) -> FileResult {
    let file = path.to_string_lossy().into_owned();
    let bytes = match std::fs::read(path) {
        Ok(b) => b,
        Err(e) => {
            return FileResult {
                file,
                hash: String::new(),
                bytes: 0,
                outcome: Outcome::Failed(FileError {
                    message: format!("cannot read: {e}"),
                    at: None,
                }),
            }
        }
    };
    let hash: String = Sha256::digest(&bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    let outcome = if known(&hash) {
        Outcome::Known
    } else {
        match clips_of(path, &bytes, options, compute) {
            Ok(c) => Outcome::Clips(c),
            Err(e) => Outcome::Failed(e),
        }
    };
    FileResult {
        file,
        hash,
        bytes: bytes.len() as u64,
        outcome,
    }
}

fn clips_of(
    path: &Path,
    bytes: &[u8],
    options: &Options,
    compute: bool,
) -> Result<Vec<ClipResult>, FileError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    let plain = |message: String| FileError { message, at: None };
    let mut clips: Vec<(Option<String>, Clip, Vec<String>)> = Vec::new();
    match ext.as_str() {
        "bvh" => {
            let b = parse_bvh(bytes, &options.read).map_err(|e| FileError {
                message: e.message.clone(),
                at: Some((e.line, e.column)),
            })?;
            let w = b.warnings.iter().map(|w| w.to_string()).collect();
            clips.push((None, b.clip, w));
        }
        "glb" | "gltf" => {
            let g = parse_gltf(bytes, path.parent()).map_err(|e| match e {
                ReadError::Json(j) => plain(format!("{}: {}", j.at, j.message)),
                ReadError::Io(e) => plain(e.to_string()),
            })?;
            // Skins of the same joints (meshes of one character) animate the same
            // clips: each skeleton once.
            let mut seen: Vec<&[usize]> = Vec::new();
            for skin in &g.skins {
                if seen.contains(&skin.joint_nodes.as_slice()) {
                    continue;
                }
                seen.push(&skin.joint_nodes);
                for a in &skin.animations {
                    clips.push((Some(a.name.clone()), a.clip.clone(), g.warnings.clone()));
                }
            }
            if clips.is_empty() {
                return Err(plain(format!(
                    "no animation of a skin ({} skin(s), {} animation(s) of morph weights only)",
                    g.skins.len(),
                    g.morph_animations.len()
                )));
            }
        }
        _ => {
            return Err(plain(
                "not a capture file: expected .bvh, .glb or .gltf".to_string(),
            ))
        }
    }
    let mut out = Vec::new();
    for (animation, clip, mut warnings) in clips {
        let (units, scale) = match options.scale {
            super::Scale::Fixed(s) => (None, s),
            super::Scale::Auto => {
                let (u, s) = auto_units(rest_height(clip.skeleton()));
                (Some(u.to_string()), s)
            }
        };
        let mut clip = if scale != 1.0 {
            clip.scaled(scale as f32)
        } else {
            clip
        };
        if let Some(fps) = options.fps {
            if (clip.frame_time() - 1.0 / fps).abs() > 1e-12 && clip.num_frames() > 0 {
                clip = clip
                    .resample(fps)
                    .map_err(|e| plain(format!("resampling to {fps} fps: {e}")))?;
            }
        }
        if clip.num_frames() == 0 {
            return Err(plain("no frames".to_string()));
        }
        let arrays = if compute {
            ClipArrays::compute(&clip, &options.features)
        } else {
            ClipArrays::none(clip.num_frames(), clip.num_joints())
        };
        warnings.extend(ClipArrays::stand_ins(clip.skeleton(), &options.features));
        let sk = clip.skeleton();
        out.push(ClipResult {
            animation,
            names: sk.names().to_vec(),
            parents: sk.parents().to_vec(),
            offsets: (0..sk.len()).map(|j| sk.offset(j).to_array()).collect(),
            fps: clip.fps(),
            duration: clip.duration(),
            scale,
            units,
            warnings,
            arrays,
        });
    }
    Ok(out)
}

fn f64s(v: &Value) -> Vec<f64> {
    v.as_array()
        .map(|a| a.iter().filter_map(Value::as_f64).collect())
        .unwrap_or_default()
}

fn strs(v: &Value) -> Vec<String> {
    v.as_array()
        .map(|a| {
            a.iter()
                .filter_map(|s| s.as_str().map(str::to_string))
                .collect()
        })
        .unwrap_or_default()
}

impl FileResult {
    /// The result as bytes, `arrays: false` without the arrays (what the planner reads).
    pub fn to_bytes(&self, arrays: bool) -> Vec<u8> {
        let mut tail = Vec::new();
        let outcome = match &self.outcome {
            Outcome::Known => json!("known"),
            Outcome::Failed(e) => json!({"error": e.message, "at": e.at.map(|(l, c)| [l, c])}),
            Outcome::Clips(clips) => Value::Array(
                clips
                    .iter()
                    .map(|c| {
                        let lens: Vec<Value> = c
                            .arrays
                            .arrays
                            .iter()
                            .map(|(f, b)| {
                                let b = b.bytes();
                                if arrays {
                                    tail.extend_from_slice(b);
                                }
                                json!([f.name(), if arrays { b.len() } else { 0 }])
                            })
                            .collect();
                        let moments = super::arrays::moments_to_json(&c.arrays.moments);
                        json!({
                            "animation": c.animation, "names": c.names, "parents": c.parents,
                            "offsets": c.offsets.iter().flatten().map(|&x| x as f64).collect::<Vec<f64>>(),
                            "fps": c.fps, "duration": c.duration, "scale": c.scale,
                            "units": c.units, "warnings": c.warnings,
                            "frames": c.arrays.frames, "joints": c.arrays.joints,
                            "arrays": lens, "moments": moments,
                        })
                    })
                    .collect(),
            ),
        };
        let head =
            json!({"file": self.file, "hash": self.hash, "bytes": self.bytes, "outcome": outcome});
        let head = serde_json::to_vec(&head).expect("JSON values serialise");
        let mut out = (head.len() as u64).to_le_bytes().to_vec();
        out.extend(head);
        out.extend(tail);
        out
    }

    /// The inverse of [`FileResult::to_bytes`].
    pub fn from_bytes(b: &[u8]) -> Result<FileResult, String> {
        let bad = || "not a dataset file result".to_string();
        let n =
            u64::from_le_bytes(b.get(..8).ok_or_else(bad)?.try_into().map_err(|_| bad())?) as usize;
        let head: Value =
            serde_json::from_slice(b.get(8..8 + n).ok_or_else(bad)?).map_err(|_| bad())?;
        let mut tail = &b[8 + n..];
        let outcome = match &head["outcome"] {
            Value::String(s) if s == "known" => Outcome::Known,
            Value::Object(o) => Outcome::Failed(FileError {
                message: o["error"].as_str().unwrap_or("").to_string(),
                at: o["at"].as_array().map(|a| {
                    (
                        a[0].as_u64().unwrap_or(0) as usize,
                        a[1].as_u64().unwrap_or(0) as usize,
                    )
                }),
            }),
            Value::Array(clips) => {
                let mut out = Vec::new();
                for c in clips {
                    let feature =
                        |v: &Value| v.as_str().and_then(Feature::from_name).ok_or_else(bad);
                    let mut arrays = Vec::new();
                    for a in c["arrays"].as_array().ok_or_else(bad)? {
                        let len = a[1].as_u64().ok_or_else(bad)? as usize;
                        let (here, rest) = tail.split_at_checked(len).ok_or_else(bad)?;
                        let f = feature(&a[0])?;
                        arrays.push((f, Values::from_bytes(f, here)));
                        tail = rest;
                    }
                    let moments = super::arrays::moments_from_json(&c["moments"])?;
                    let offsets = f64s(&c["offsets"])
                        .chunks_exact(3)
                        .map(|o| [o[0] as f32, o[1] as f32, o[2] as f32])
                        .collect();
                    out.push(ClipResult {
                        animation: c["animation"].as_str().map(str::to_string),
                        names: strs(&c["names"]),
                        parents: c["parents"]
                            .as_array()
                            .ok_or_else(bad)?
                            .iter()
                            .map(|p| p.as_i64().unwrap_or(-1) as i32)
                            .collect(),
                        offsets,
                        fps: c["fps"].as_f64().ok_or_else(bad)?,
                        duration: c["duration"].as_f64().ok_or_else(bad)?,
                        scale: c["scale"].as_f64().ok_or_else(bad)?,
                        units: c["units"].as_str().map(str::to_string),
                        warnings: strs(&c["warnings"]),
                        arrays: ClipArrays {
                            frames: c["frames"].as_u64().ok_or_else(bad)? as usize,
                            joints: c["joints"].as_u64().ok_or_else(bad)? as usize,
                            arrays,
                            moments,
                        },
                    });
                }
                Outcome::Clips(out)
            }
            _ => return Err(bad()),
        };
        Ok(FileResult {
            file: head["file"].as_str().ok_or_else(bad)?.to_string(),
            hash: head["hash"].as_str().ok_or_else(bad)?.to_string(),
            bytes: head["bytes"].as_u64().ok_or_else(bad)?,
            outcome,
        })
    }
}
