//! glTF animations to clips: each channel's curve (STEP, LINEAR, CUBICSPLINE)
//! evaluated on the frames of the clip.
//!
//! LINEAR rotations use slerp on the shortest arc; CUBICSPLINE is the Hermite curve
//! of the glTF specification, `p(s) = (2s³-3s²+1) v_k + (s³-2s²+s) Δt b_k
//! + (-2s³+3s²) v_k+1 + (s³-s²) Δt a_k+1`, with `b_k` the out-tangent of key k and
//! `a_k+1` the in-tangent of key k+1 (rotations normalised after).
//!
//! Time is the file's own: frame 0 of a clip is glTF time 0, whatever its first key.
//! Before a channel's first key it holds its first value, after its last key its last
//! (the specification's clamping), and the clip's duration is the last key's time.
//!
//! A skin's joint matrices are the joints' global transforms, ancestors included
//! (glTF 2.0, "Skins"): nodes that are not joints but lie above a joint (a scene root,
//! an armature) or between two joints may be animated too. Their motion is carried
//! into the local transform of the joint below them, `L'_j(t) = P_j(t) L_j(t)`, with
//! `P_j` the product of the non-joint nodes between the joint and its joint parent
//! (for a root: `R⁻¹` times every node above it, `R` the skin's fixed root
//! transform), so that `R · model_j(t)` is the spec's global transform at every time.

use super::accessor::{self, err, item, opt_usize, Component, JsonError, Result};
use super::read::Nodes;
use super::{Animation, Skin};
use crate::clip::Clip;
use crate::math::{slerp, Transform};
use glam::{Mat4, Quat, Vec3, Vec4};
use serde_json::Value;

#[derive(Clone, Copy, PartialEq)]
enum Path {
    Translation,
    Rotation,
    Scale,
}

/// How a glTF sampler goes from key to key.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interpolation {
    Step,
    Linear,
    /// Hermite, with an in-tangent, the value and an out-tangent per key.
    Cubic,
}

impl Interpolation {
    pub(super) fn name(self) -> &'static str {
        match self {
            Interpolation::Step => "STEP",
            Interpolation::Linear => "LINEAR",
            Interpolation::Cubic => "CUBICSPLINE",
        }
    }
}

/// A sampler of animation `at` (`animations[i]`): its interpolation, its key times
/// (checked: at least one, finite, increasing) and its output accessor.
pub(super) fn sampler(
    doc: &Value,
    buffers: &[Vec<u8>],
    samplers: &[Value],
    si: usize,
    at: &str,
    from: &str,
) -> Result<(Interpolation, Vec<f64>, usize)> {
    let Some(sampler) = samplers.get(si) else {
        return err(
            format!("{from}.sampler"),
            format!(
                "refers to samplers[{si}], the animation has {}",
                samplers.len()
            ),
        );
    };
    let sat = format!("{at}.samplers[{si}]");
    let interp = match sampler
        .get("interpolation")
        .and_then(Value::as_str)
        .unwrap_or("LINEAR")
    {
        "LINEAR" => Interpolation::Linear,
        "STEP" => Interpolation::Step,
        "CUBICSPLINE" => Interpolation::Cubic,
        other => {
            return err(
                format!("{sat}.interpolation"),
                format!("expected LINEAR, STEP or CUBICSPLINE, found {other:?}"),
            )
        }
    };
    let ti = accessor::req_usize(sampler, &sat, "input")?;
    let times = accessor::read(
        doc,
        buffers,
        ti,
        &format!("{sat}.input"),
        &["SCALAR"],
        &[Component::F32],
    )?
    .values;
    if times.is_empty() {
        return err(
            format!("accessors[{ti}].count"),
            "an animation input needs at least one key",
        );
    }
    if let Some(k) = times.iter().position(|t| !t.is_finite()) {
        return err(
            format!("accessors[{ti}]"),
            format!("key {k} has time {}", times[k]),
        );
    }
    if let Some(k) = times.windows(2).position(|w| w[1] <= w[0]) {
        return err(
            format!("accessors[{ti}]"),
            format!(
                "key times must increase: key {} at {} follows {}",
                k + 1,
                times[k + 1],
                times[k]
            ),
        );
    }
    let oi = accessor::req_usize(sampler, &sat, "output")?;
    Ok((interp, times, oi))
}

struct Channel {
    node: usize,
    path: Path,
    interp: Interpolation,
    times: Vec<f64>,
    /// Per key: the value, or (in-tangent, value, out-tangent) for CUBICSPLINE.
    values: Vec<Vec4>,
}

impl Channel {
    fn value(&self, k: usize) -> Vec4 {
        match self.interp {
            Interpolation::Cubic => self.values[3 * k + 1],
            _ => self.values[k],
        }
    }

    /// The curve at time `t` (clamped to the first and last keys).
    fn eval(&self, t: f64) -> Vec4 {
        let n = self.times.len();
        if t <= self.times[0] || n == 1 {
            return self.value(0);
        }
        if t >= self.times[n - 1] {
            return self.value(n - 1);
        }
        let k = self.times.partition_point(|&x| x <= t) - 1;
        let dt = self.times[k + 1] - self.times[k];
        let s = ((t - self.times[k]) / dt) as f32;
        let (a, b) = (self.value(k), self.value(k + 1));
        match self.interp {
            Interpolation::Step => a,
            Interpolation::Linear if self.path == Path::Rotation => {
                Vec4::from(slerp(Quat::from_vec4(a), Quat::from_vec4(b), s))
            }
            Interpolation::Linear => a.lerp(b, s),
            Interpolation::Cubic => {
                let (s2, s3) = (s * s, s * s * s);
                let d = dt as f32;
                let out_k = self.values[3 * k + 2];
                let in_k1 = self.values[3 * (k + 1)];
                let v = a * (2.0 * s3 - 3.0 * s2 + 1.0)
                    + out_k * (d * (s3 - 2.0 * s2 + s))
                    + b * (-2.0 * s3 + 3.0 * s2)
                    + in_k1 * (d * (s3 - s2));
                if self.path == Path::Rotation {
                    v.normalize_or(Vec4::W)
                } else {
                    v
                }
            }
        }
    }

    /// Applies the curve at `t` to a node's local transform.
    fn apply(&self, t: f64, local: &mut Transform) {
        let v = self.eval(t);
        match self.path {
            Path::Translation => local.translation = v.truncate(),
            Path::Rotation => local.rotation = Quat::from_vec4(v).normalize(),
            Path::Scale => local.scale = v.truncate(),
        }
    }
}

/// Animation `ai`'s JSON path, samplers and channels.
pub(super) fn parts(doc: &Value, ai: usize) -> Result<(String, Vec<Value>, Vec<Value>)> {
    let a = item(doc, "animations", ai, "animations")?;
    let array = |key: &str| {
        a.get(key)
            .and_then(Value::as_array)
            .cloned()
            .unwrap_or_default()
    };
    Ok((
        format!("animations[{ai}]"),
        array("samplers"),
        array("channels"),
    ))
}

/// Every transform channel of animation `ai` (morph weights are not clip data).
fn channels(
    doc: &Value,
    buffers: &[Vec<u8>],
    ai: usize,
    node_count: usize,
) -> Result<Vec<Channel>> {
    let (at, samplers, list) = parts(doc, ai)?;
    let mut out = Vec::new();
    for (ci, c) in list.iter().enumerate() {
        let cat = format!("{at}.channels[{ci}]");
        let target = c.get("target").cloned().unwrap_or(Value::Null);
        let path = match target.get("path").and_then(Value::as_str) {
            Some("translation") => Path::Translation,
            Some("rotation") => Path::Rotation,
            Some("scale") => Path::Scale,
            // Morph target weights are kept for the blend-shape work, not in clips.
            Some("weights") => continue,
            other => {
                return err(
                    format!("{cat}.target.path"),
                    format!("expected translation, rotation, scale or weights, found {other:?}"),
                )
            }
        };
        let Some(node) = opt_usize(&target, &format!("{cat}.target"), "node")? else {
            continue;
        };
        if node >= node_count {
            return err(
                format!("{cat}.target.node"),
                format!("refers to nodes[{node}], the file has {node_count}"),
            );
        }
        let si = accessor::req_usize(c, &cat, "sampler")?;
        let (interp, times, oi) = sampler(doc, buffers, &samplers, si, &at, &cat)?;
        let sat = format!("{at}.samplers[{si}]");
        let (ty, comps): (&[&str], &[Component]) = match path {
            Path::Rotation => (
                &["VEC4"],
                &[
                    Component::F32,
                    Component::I8,
                    Component::U8,
                    Component::I16,
                    Component::U16,
                ],
            ),
            _ => (&["VEC3"], &[Component::F32]),
        };
        let d = accessor::read(doc, buffers, oi, &format!("{sat}.output"), ty, comps)?;
        let per_key = if interp == Interpolation::Cubic { 3 } else { 1 };
        if d.count() != times.len() * per_key {
            return err(
                format!("accessors[{oi}].count"),
                format!(
                    "{} values for {} keys ({} per key)",
                    d.count(),
                    times.len(),
                    per_key
                ),
            );
        }
        let values = (0..d.count())
            .map(|i| {
                let e = d.element(i);
                Vec4::new(
                    e[0] as f32,
                    e[1] as f32,
                    e[2] as f32,
                    e.get(3).map_or(0.0, |&w| w as f32),
                )
            })
            .collect();
        out.push(Channel {
            node,
            path,
            interp,
            times,
            values,
        });
    }
    Ok(out)
}

/// How finely the smallest key spacing may be divided to put every key on a frame.
const MAX_SUBDIVISION: usize = 64;
/// Frames times joints a clip sampled from glTF may hold (a file's key times could
/// otherwise ask for any number).
const MAX_SAMPLES: usize = 50_000_000;
/// The finest frame spacing a clip is sampled at.
const MIN_STEP: f64 = 1.0 / 240.0;

/// How far a key time may be from its frame and still be on it: key times are f32, so
/// a frame time `k h` written by any tool comes back rounded to within half an f32
/// ulp; `4 ε |t|` leaves room for times summed in f32, and a thousandth of a frame for
/// times written in short decimals.
fn on_grid(t: f64, h: f64) -> bool {
    let k = (t / h).round();
    (t - k * h).abs() <= 4.0 * f32::EPSILON as f64 * t.abs() + 1e-3 * h
}

/// `h` rounded to `digits` significant decimal digits.
fn round_significant(h: f64, digits: i32) -> f64 {
    let scale = 10f64.powi(digits - 1 - h.log10().floor() as i32);
    (h * scale).round() / scale
}

/// The frame spacing for key times `times` (sorted, distinct, 0 among them): the
/// largest step from time 0 that puts every key on a frame, at least [`MIN_STEP`].
///
/// `hint` is a step the file states (osteon writes its clip's frame time in the
/// animation's `extras`), taken when every key sits on it. Otherwise the step is found
/// from the smallest key spacing or a whole fraction of it (a key 0.2 s after a run of
/// 1/24 s steps gives 1/120 s), refined key by key (f32 times at 40 s are off by
/// 4e-6, enough to miscount frames of a long clip), then given its plainest spelling
/// that still fits: a whole number of frames per second, else the fewest decimal
/// digits (a BVH's 0.0083333 comes back as 0.0083333, not 0.0083332998). Keys that fit
/// no grid are approximated by the frames around them.
fn frame_step(times: &[f64], hint: Option<f64>) -> f64 {
    let fits = |h: f64| h >= MIN_STEP * (1.0 - 1e-9) && times.iter().all(|&t| on_grid(t, h));
    if let Some(h) = hint.filter(|&h| h.is_finite() && h > 0.0 && fits(h)) {
        return h;
    }
    if times.len() < 2 {
        return 1.0 / 30.0;
    }
    let last = times[times.len() - 1];
    let min_gap = times
        .windows(2)
        .map(|w| w[1] - w[0])
        .fold(f64::INFINITY, f64::min);
    for m in 1..=MAX_SUBDIVISION {
        let mut h = min_gap / m as f64;
        if h < MIN_STEP * (1.0 - 1e-3) {
            break;
        }
        for &t in times {
            let k = (t / h).round();
            if k >= 1.0 {
                h = t / k;
            }
        }
        if !fits(h) {
            continue;
        }
        let frames = (last / h).round();
        let same = |g: f64| fits(g) && (last / g).round() == frames;
        let fps = (1.0 / h).round();
        if fps >= 1.0 && same(1.0 / fps) {
            return 1.0 / fps;
        }
        return (1..=15)
            .map(|d| round_significant(h, d))
            .find(|&g| g > 0.0 && same(g))
            .unwrap_or(h);
    }
    min_gap.max(MIN_STEP)
}

/// For joint `i` of a skin: the non-joint nodes whose transforms sit between it and
/// its joint parent (for a root, every node above it), top-down.
fn between(nodes: &Nodes, joint_nodes: &[usize], is_joint: &[bool]) -> Vec<Vec<usize>> {
    joint_nodes
        .iter()
        .map(|&n| {
            let mut path = Vec::new();
            let mut p = nodes.parent[n];
            while let Some(q) = p {
                if is_joint[q] {
                    break;
                }
                path.push(q);
                p = nodes.parent[q];
            }
            path.reverse();
            path
        })
        .collect()
}

/// One clip per animation that moves any joint of `skin` or any node above or between
/// its joints.
pub(super) fn skin_clips(
    doc: &Value,
    buffers: &[Vec<u8>],
    nodes: &Nodes,
    skin: &Skin,
    warnings: &mut Vec<String>,
) -> Result<Vec<Animation>> {
    let node_count = nodes.local.len();
    let mut is_joint = vec![false; node_count];
    for &n in &skin.joint_nodes {
        is_joint[n] = true;
    }
    let paths = between(nodes, &skin.joint_nodes, &is_joint);
    let mut relevant = is_joint.clone();
    for p in &paths {
        for &q in p {
            relevant[q] = true;
        }
    }
    let sk = &skin.skeleton;
    let j = sk.len();
    let root_inv = skin.root_transform.inverse();
    // `P_j` of the module comment from the nodes' local transforms `local`: what goes
    // above joint i's own transform. `None` when it is the identity.
    let rest_fold = |i: usize, local: &dyn Fn(usize) -> Transform| -> Option<Mat4> {
        let mut m = Mat4::IDENTITY;
        for &q in &paths[i] {
            m *= local(q).to_mat4();
        }
        if sk.parent(i).is_none() {
            m = root_inv * m;
        }
        (m != Mat4::IDENTITY).then_some(m)
    };
    let count = doc
        .get("animations")
        .and_then(Value::as_array)
        .map_or(0, Vec::len);
    let mut out = Vec::new();
    for ai in 0..count {
        let mut chans = channels(doc, buffers, ai, node_count)?;
        chans.retain(|c| relevant[c.node]);
        if chans.is_empty() {
            continue;
        }
        let anim = item(doc, "animations", ai, "animations")?;
        let name = anim
            .get("name")
            .and_then(Value::as_str)
            .map_or_else(|| format!("animation{ai}"), str::to_string);
        let mut moved = vec![false; node_count];
        for c in &chans {
            moved[c.node] = true;
        }
        let path_moves: Vec<bool> = paths.iter().map(|p| p.iter().any(|&q| moved[q])).collect();
        let joint_moves: Vec<bool> = skin.joint_nodes.iter().map(|&n| moved[n]).collect();
        // At rest, as the skeleton was built: a root under the skin's root transform
        // itself folds nothing (inverse times itself is not the identity in floats).
        let rest_local = |q: usize| nodes.local[q];
        let folds: Vec<Option<Mat4>> = (0..j)
            .map(|i| {
                let n = skin.joint_nodes[i];
                let above = nodes.parent[n].map_or(Mat4::IDENTITY, |p| nodes.world[p]);
                if sk.parent(i).is_none() && above == skin.root_transform {
                    None
                } else {
                    rest_fold(i, &rest_local)
                }
            })
            .collect();

        let mut times: Vec<f64> = chans.iter().flat_map(|c| c.times.iter().copied()).collect();
        let first = times.iter().copied().fold(f64::INFINITY, f64::min);
        // glTF times start at 0 or later; a file that starts before 0 has its clip
        // start at its first key.
        let start = first.min(0.0);
        if start < 0.0 {
            warnings.push(format!(
                "animations[{ai}] ('{name}') has keys before 0 s (from {first} s): the clip starts at its first key"
            ));
        }
        for t in &mut times {
            *t -= start;
        }
        times.push(0.0);
        times.sort_by(f64::total_cmp);
        times.dedup_by(|b, a| (*b - *a).abs() <= 4.0 * f32::EPSILON as f64 * b.abs());
        let last = times[times.len() - 1];
        let hint = anim
            .pointer("/extras/osteon/frameTime")
            .and_then(Value::as_f64);
        let h = frame_step(&times, hint);
        let frames = (last / h).round() as usize + 1;
        if frames.saturating_mul(j.max(1)) > MAX_SAMPLES {
            return err(
                format!("animations[{ai}]"),
                format!("{last:.3} s sampled every {h:.6} s is {frames} frames of {j} joints: more than osteon samples ({MAX_SAMPLES} joint poses)"),
            );
        }
        let mut rotations = Vec::with_capacity(frames * j);
        let mut translations = Vec::with_capacity(frames * j);
        let mut scales = Vec::with_capacity(frames * j);
        let mut local: Vec<Transform> = nodes.local.clone();
        for f in 0..frames {
            let t = (f as f64 * h).min(last) + start;
            for c in &chans {
                c.apply(t, &mut local[c.node]);
            }
            for i in 0..j {
                let n = skin.joint_nodes[i];
                let tr = if !joint_moves[i] && !path_moves[i] {
                    sk.rest()[i]
                } else {
                    let fold = if path_moves[i] {
                        rest_fold(i, &|q| local[q])
                    } else {
                        folds[i]
                    };
                    match fold {
                        None => local[n],
                        Some(p) => Transform::from_mat4(&(p * local[n].to_mat4())),
                    }
                };
                rotations.push(tr.rotation);
                translations.push(tr.translation);
                scales.push(tr.scale);
            }
        }
        let bad = |e: crate::clip::ClipError| JsonError {
            at: format!("animations[{ai}]"),
            message: e.to_string(),
        };
        let mut clip = Clip::new(sk.clone(), h, rotations, translations).map_err(bad)?;
        if scales.iter().any(|&s| s != Vec3::ONE) {
            clip = clip.with_scales(scales).map_err(bad)?;
        }
        out.push(Animation { name, clip });
    }
    Ok(out)
}
