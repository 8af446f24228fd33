//! The training arrays of one clip, one row a frame, and their moments for the
//! corpus statistics.
//!
//! With `q` a joint's local rotation, `p` its model-space position, `dt` the frame
//! time, and the character space of each frame (root on the floor, turned to the
//! facing `(sin h, 0, cos h)`, as [`crate::motion::features::character_frames`] finds it from the
//! hips' line):
//! - `quaternions` `(x, y, z, w)`, hemisphere-continuous: the first frame has `w ≥ 0`,
//!   each next one is `±q`, whichever is nearer the frame before (`q·q' ≥ 0`);
//! - `rot6d` (Zhou et al. 2019): the first two columns of `R(q)`, `R00 R10 R20 R01 R11
//!   R21`; `matrices` `R(q)` row by row; `axis_angle` `θ n` with `θ ∈ [0, π]`;
//! - `positions_world` `p`; `positions_local` `R_y(-h) (p - (x_root, 0, z_root))`, the
//!   frame's character space (root-relative on the floor, heading removed, height kept);
//! - `velocities` `(p[f+1] - p[f-1]) / 2dt` (one-sided at the clip's ends);
//! - `root` `(x, z, cos h, sin h)`: the root joint on the floor and the heading;
//! - `contacts` (left, right foot; 0 or 1): the footlock's detector
//!   ([`crate::ik::footlock::contacts`]).
//!
//! A skeleton without two feet has no hips' line: its heading is the root joint's
//! `+Z` turned by its rotation, laid on the floor, and its contacts are all 0 (the
//! caller says so in a warning).

use super::stats::Moments;
use super::zarr::Dtype;
use crate::clip::Clip;
use crate::ik::footlock;
use crate::motion::features::{character_frames, to_local, Body};
use crate::motion::FloorAlign;
use glam::{Mat3, Quat, Vec3};

/// One array of the dataset.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Feature {
    Quaternions,
    Rot6d,
    AxisAngle,
    Matrices,
    PositionsWorld,
    PositionsLocal,
    Velocities,
    Root,
    Contacts,
}

impl Feature {
    pub const ALL: [Feature; 9] = [
        Feature::Quaternions,
        Feature::Rot6d,
        Feature::AxisAngle,
        Feature::Matrices,
        Feature::PositionsWorld,
        Feature::PositionsLocal,
        Feature::Velocities,
        Feature::Root,
        Feature::Contacts,
    ];

    /// What a dataset holds unless told otherwise: everything but the two rotation
    /// forms that the others give at once (axis-angle, matrices).
    pub const DEFAULT: [Feature; 7] = [
        Feature::Quaternions,
        Feature::Rot6d,
        Feature::PositionsWorld,
        Feature::PositionsLocal,
        Feature::Velocities,
        Feature::Root,
        Feature::Contacts,
    ];

    /// The array's name in the store.
    pub fn name(self) -> &'static str {
        match self {
            Feature::Quaternions => "quaternions",
            Feature::Rot6d => "rot6d",
            Feature::AxisAngle => "axis_angle",
            Feature::Matrices => "matrices",
            Feature::PositionsWorld => "positions_world",
            Feature::PositionsLocal => "positions_local",
            Feature::Velocities => "velocities",
            Feature::Root => "root",
            Feature::Contacts => "contacts",
        }
    }

    /// The feature of a store's array name.
    pub fn from_name(name: &str) -> Option<Feature> {
        Feature::ALL.into_iter().find(|f| f.name() == name)
    }

    /// A comma-separated list of names (`positions` is both kinds, `all` every one),
    /// in the store's order, each once.
    pub fn parse_list(s: &str) -> Result<Vec<Feature>, String> {
        let mut out = Vec::new();
        for word in s.split(',').map(str::trim).filter(|w| !w.is_empty()) {
            match word {
                "all" => out.extend(Feature::ALL),
                "positions" => out.extend([Feature::PositionsWorld, Feature::PositionsLocal]),
                _ => match Feature::from_name(word) {
                    Some(f) => out.push(f),
                    None => {
                        let names: Vec<&str> = Feature::ALL.iter().map(|f| f.name()).collect();
                        return Err(format!(
                            "unknown feature '{word}' (features: {}, positions, all)",
                            names.join(", ")
                        ));
                    }
                },
            }
        }
        if out.is_empty() {
            return Err("no features named".into());
        }
        out.sort();
        out.dedup();
        Ok(out)
    }

    pub fn dtype(self) -> Dtype {
        match self {
            Feature::Contacts => Dtype::U8,
            _ => Dtype::F32,
        }
    }

    /// The shape of one frame's row.
    pub fn row_shape(self, joints: usize) -> Vec<usize> {
        match self {
            Feature::Quaternions => vec![joints, 4],
            Feature::Rot6d => vec![joints, 6],
            Feature::Matrices => vec![joints, 3, 3],
            Feature::AxisAngle
            | Feature::PositionsWorld
            | Feature::PositionsLocal
            | Feature::Velocities => vec![joints, 3],
            Feature::Root => vec![4],
            Feature::Contacts => vec![2],
        }
    }

    /// The axes' names (xarray's dimensions).
    pub fn dims(self) -> Vec<String> {
        let d: &[&str] = match self {
            Feature::Quaternions => &["frame", "joint", "xyzw"],
            Feature::Rot6d => &["frame", "joint", "sixd"],
            Feature::Matrices => &["frame", "joint", "row", "column"],
            Feature::AxisAngle
            | Feature::PositionsWorld
            | Feature::PositionsLocal
            | Feature::Velocities => &["frame", "joint", "xyz"],
            Feature::Root => &["frame", "trajectory"],
            Feature::Contacts => &["frame", "foot"],
        };
        d.iter().map(|s| s.to_string()).collect()
    }

    /// Values in one frame's row.
    pub fn width(self, joints: usize) -> usize {
        self.row_shape(joints).iter().product()
    }
}

/// A feature's values over a clip's frames, in the feature's element type.
#[derive(Debug, Clone, PartialEq)]
pub enum Values {
    F32(Vec<f32>),
    U8(Vec<u8>),
}

impl Values {
    /// The values as little-endian bytes (the store's).
    pub fn bytes(&self) -> &[u8] {
        match self {
            Values::F32(v) => bytemuck::cast_slice(v),
            Values::U8(v) => v,
        }
    }

    /// Values of `feature`'s type from bytes.
    pub fn from_bytes(feature: Feature, b: &[u8]) -> Values {
        match feature.dtype() {
            Dtype::U8 => Values::U8(b.to_vec()),
            _ => Values::F32(bytemuck::pod_collect_to_vec(b)),
        }
    }
}

/// The arrays of one clip: for each feature asked, `frames` rows, and its moments
/// over the frames.
#[derive(Debug, Clone, PartialEq)]
pub struct ClipArrays {
    pub frames: usize,
    pub joints: usize,
    pub arrays: Vec<(Feature, Values)>,
    pub moments: Vec<(Feature, Moments)>,
}

#[cfg(target_endian = "big")]
compile_error!("the dataset's arrays are written as the host's bytes, which must be little-endian");

impl ClipArrays {
    /// The rows of `feature`, as bytes.
    pub fn bytes(&self, feature: Feature) -> Option<&[u8]> {
        self.arrays
            .iter()
            .find(|(f, _)| *f == feature)
            .map(|(_, v)| v.bytes())
    }

    /// Computes `features` for every frame of `clip`.
    pub fn compute(clip: &Clip, features: &[Feature]) -> ClipArrays {
        let sk = clip.skeleton();
        let (n, j) = (clip.num_frames(), sk.len());
        let dt = clip.frame_time();
        let wants = |f: Feature| features.contains(&f);
        let needs_world = [
            Feature::PositionsWorld,
            Feature::PositionsLocal,
            Feature::Velocities,
            Feature::Root,
            Feature::Contacts,
        ]
        .into_iter()
        .any(wants);
        let mut world = Vec::new();
        if needs_world {
            world = vec![Vec3::ZERO; n * j];
            clip.world_positions(0..n, &mut world)
                .expect("a clip's frames fit its skeleton");
        }
        let body = Body::find(sk).ok();
        let chars: Vec<FloorAlign> = if wants(Feature::PositionsLocal) || wants(Feature::Root) {
            match &body {
                Some(b) if n > 0 => character_frames(&world, j, b, dt),
                _ => root_frames(clip, &world),
            }
        } else {
            Vec::new()
        };
        let quats = if [
            Feature::Quaternions,
            Feature::Rot6d,
            Feature::Matrices,
            Feature::AxisAngle,
        ]
        .into_iter()
        .any(wants)
        {
            continuous(clip.rotations(), j)
        } else {
            Vec::new()
        };
        let mut arrays = Vec::new();
        let mut moments = Vec::new();
        for &f in features {
            let w = f.width(j);
            let bytes = match f {
                Feature::Contacts => {
                    let c = contacts(clip, &world, body.as_ref());
                    moments.push((f, Moments::of_u8(&c, w)));
                    Values::U8(c)
                }
                _ => {
                    let mut v = vec![0f32; n * w];
                    fill(f, &mut v, &quats, &world, &chars, j, dt);
                    moments.push((f, Moments::of(&v, w)));
                    Values::F32(v)
                }
            };
            arrays.push((f, bytes));
        }
        ClipArrays {
            frames: n,
            joints: j,
            arrays,
            moments,
        }
    }

    /// What `features` of a clip of `skeleton` hold in place of what they mean
    /// (the manifest's warnings): without two feet, the heading is the root's and
    /// there are no contacts.
    pub fn stand_ins(skeleton: &crate::skeleton::Skeleton, features: &[Feature]) -> Vec<String> {
        let mut out = Vec::new();
        if Body::find(skeleton).is_err() {
            if features.contains(&Feature::PositionsLocal) || features.contains(&Feature::Root) {
                out.push(
                    "no two feet found: the heading is the root joint's +Z on the floor"
                        .to_string(),
                );
            }
            if features.contains(&Feature::Contacts) {
                out.push("no two feet found: contacts are all 0".to_string());
            }
        }
        out
    }

    /// The frames of a clip whose arrays were not computed (a scan).
    pub fn none(frames: usize, joints: usize) -> ClipArrays {
        ClipArrays {
            frames,
            joints,
            arrays: Vec::new(),
            moments: Vec::new(),
        }
    }
}

/// A clip's moments as JSON, `[[feature, n, mean, M2], ...]` (f64 in the shortest
/// form that reads back the same bits): how they travel between processes.
pub fn moments_to_json(m: &[(Feature, Moments)]) -> serde_json::Value {
    serde_json::Value::Array(
        m.iter()
            .map(|(f, x)| serde_json::json!([f.name(), x.n, x.mean, x.m2]))
            .collect(),
    )
}

/// The inverse of [`moments_to_json`].
pub fn moments_from_json(v: &serde_json::Value) -> Result<Vec<(Feature, Moments)>, String> {
    let bad = || "not a clip's moments".to_string();
    let f64s = |v: &serde_json::Value| -> Vec<f64> {
        v.as_array()
            .map(|a| a.iter().filter_map(serde_json::Value::as_f64).collect())
            .unwrap_or_default()
    };
    v.as_array()
        .ok_or_else(bad)?
        .iter()
        .map(|m| {
            let f = m[0].as_str().and_then(Feature::from_name).ok_or_else(bad)?;
            let n = m[1].as_u64().ok_or_else(bad)?;
            Ok((
                f,
                Moments {
                    n,
                    mean: f64s(&m[2]),
                    m2: f64s(&m[3]),
                },
            ))
        })
        .collect()
}

/// Each joint's rotations made hemisphere-continuous over the frames.
fn continuous(rotations: &[Quat], j: usize) -> Vec<Quat> {
    let mut q = rotations.to_vec();
    for k in 0..j.min(q.len()) {
        if q[k].w < 0.0 {
            q[k] = -q[k];
        }
    }
    for i in j..q.len() {
        if q[i].dot(q[i - j]) < 0.0 {
            q[i] = -q[i];
        }
    }
    q
}

/// The rows of a float feature into `out` (`frames × width`).
fn fill(
    f: Feature,
    out: &mut [f32],
    quats: &[Quat],
    world: &[Vec3],
    chars: &[FloorAlign],
    j: usize,
    dt: f64,
) {
    match f {
        Feature::Quaternions => {
            for (o, q) in out.chunks_exact_mut(4).zip(quats) {
                o.copy_from_slice(&q.to_array());
            }
        }
        Feature::Rot6d => {
            for (o, q) in out.chunks_exact_mut(6).zip(quats) {
                let m = Mat3::from_quat(*q);
                o[..3].copy_from_slice(&m.x_axis.to_array());
                o[3..].copy_from_slice(&m.y_axis.to_array());
            }
        }
        Feature::Matrices => {
            for (o, q) in out.chunks_exact_mut(9).zip(quats) {
                // Rows of R: glam's columns transposed.
                let m = Mat3::from_quat(*q).transpose();
                o.copy_from_slice(&m.to_cols_array());
            }
        }
        Feature::AxisAngle => {
            for (o, q) in out.chunks_exact_mut(3).zip(quats) {
                o.copy_from_slice(&axis_angle(*q).to_array());
            }
        }
        Feature::PositionsWorld => {
            for (o, p) in out.chunks_exact_mut(3).zip(world) {
                o.copy_from_slice(&p.to_array());
            }
        }
        Feature::PositionsLocal => {
            for (f, c) in chars.iter().enumerate() {
                let rows = &mut out[f * j * 3..(f + 1) * j * 3];
                for (o, p) in rows.chunks_exact_mut(3).zip(&world[f * j..(f + 1) * j]) {
                    o.copy_from_slice(&to_local(c, *p).to_array());
                }
            }
        }
        Feature::Velocities => {
            let n = world.len() / j.max(1);
            for f in 0..n {
                let (a, b) = (f.saturating_sub(1), (f + 1).min(n - 1));
                if a == b {
                    continue; // one frame: no motion to measure
                }
                let s = 1.0 / ((b - a) as f64 * dt) as f32;
                for k in 0..j {
                    let v = (world[b * j + k] - world[a * j + k]) * s;
                    out[(f * j + k) * 3..(f * j + k) * 3 + 3].copy_from_slice(&v.to_array());
                }
            }
        }
        Feature::Root => {
            for (o, c) in out.chunks_exact_mut(4).zip(chars) {
                let (s, co) = c.angle.sin_cos();
                o.copy_from_slice(&[c.x, c.z, co, s]);
            }
        }
        Feature::Contacts => unreachable!("contacts are bytes"),
    }
}

/// `θ n` of a unit quaternion, `θ` in `[0, π]` (computed in f64: near `θ = 0` the
/// axis is a ratio of small numbers).
fn axis_angle(q: Quat) -> Vec3 {
    let (x, y, z, w) = (q.x as f64, q.y as f64, q.z as f64, q.w as f64);
    let (x, y, z, w) = if w < 0.0 {
        (-x, -y, -z, -w)
    } else {
        (x, y, z, w)
    };
    let s = (x * x + y * y + z * z).sqrt();
    if s < 1e-12 {
        // θ ≈ 2 s: θ n ≈ 2 v.
        return Vec3::new((2.0 * x) as f32, (2.0 * y) as f32, (2.0 * z) as f32);
    }
    let k = 2.0 * s.atan2(w) / s;
    Vec3::new((k * x) as f32, (k * y) as f32, (k * z) as f32)
}

/// Character spaces for a skeleton without feet: the root joint on the floor, facing
/// its rotated `+Z`.
fn root_frames(clip: &Clip, world: &[Vec3]) -> Vec<FloorAlign> {
    let sk = clip.skeleton();
    let j = sk.len();
    let Some(root) = sk.roots().next() else {
        return vec![FloorAlign::IDENTITY; clip.num_frames()];
    };
    (0..clip.num_frames())
        .map(|f| {
            let q = clip.rotations()[f * j + root] * sk.rest()[root].rotation;
            let d = q * Vec3::Z;
            let p = world.get(f * j + root).copied().unwrap_or(Vec3::ZERO);
            let angle = if d.x.abs() + d.z.abs() < 1e-6 {
                0.0
            } else {
                d.x.atan2(d.z)
            };
            FloorAlign {
                angle,
                x: p.x,
                z: p.z,
            }
        })
        .collect()
}

/// Per frame, 1 where the left (then right) foot is in contact.
fn contacts(clip: &Clip, world: &[Vec3], body: Option<&Body>) -> Vec<u8> {
    let n = clip.num_frames();
    let mut out = vec![0u8; n * 2];
    let Some(body) = body else { return out };
    let j = clip.num_joints();
    let height = footlock::contact_height(clip.skeleton());
    for (side, &foot) in body.feet.iter().enumerate() {
        let path: Vec<Vec3> = (0..n).map(|f| world[f * j + foot]).collect();
        for (s, e) in footlock::contacts(&path, clip.frame_time(), height) {
            for f in s..=e {
                out[f * 2 + side] = 1;
            }
        }
    }
    out
}
