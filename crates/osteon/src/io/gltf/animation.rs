//! glTF animations to clips: each channel's curve (STEP, LINEAR, CUBICSPLINE)
//! evaluated on the frames of the clip.
//!
//! LINEAR rotations use slerp on the shortest arc; CUBICSPLINE is the Hermite curve
//! of the glTF specification, `p(s) = (2s³-3s²+1) v_k + (s³-2s²+s) Δt b_k
//! + (-2s³+3s²) v_k+1 + (s³-s²) Δt a_k+1`, with `b_k` the out-tangent of key k and
//! `a_k+1` the in-tangent of key k+1 (rotations normalised after).

use super::accessor::{self, err, item, opt_usize, Component, JsonError, Result};
use super::read::Nodes;
use super::{Animation, Skin};
use crate::clip::Clip;
use crate::math::slerp;
use glam::{Quat, Vec3, Vec4};
use serde_json::Value;

#[derive(Clone, Copy, PartialEq)]
enum Path {
    Translation,
    Rotation,
    Scale,
}

#[derive(Clone, Copy, PartialEq)]
enum Interp {
    Step,
    Linear,
    Cubic,
}

struct Channel {
    joint: usize,
    path: Path,
    interp: Interp,
    times: Vec<f64>,
    /// Per key: the value, or (in-tangent, value, out-tangent) for CUBICSPLINE.
    values: Vec<Vec4>,
}

impl Channel {
    fn value(&self, k: usize) -> Vec4 {
        match self.interp {
            Interp::Cubic => self.values[3 * k + 1],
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
            Interp::Step => a,
            Interp::Linear if self.path == Path::Rotation => {
                Vec4::from(slerp(Quat::from_vec4(a), Quat::from_vec4(b), s))
            }
            Interp::Linear => a.lerp(b, s),
            Interp::Cubic => {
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
}

fn channels(
    doc: &Value,
    buffers: &[Vec<u8>],
    ai: usize,
    joint_of_node: &[Option<usize>],
    warnings: &mut Vec<String>,
) -> Result<Vec<Channel>> {
    let at = format!("animations[{ai}]");
    let a = item(doc, "animations", ai, "animations")?;
    let samplers = a
        .get("samplers")
        .and_then(Value::as_array)
        .cloned()
        .unwrap_or_default();
    let mut out = Vec::new();
    for (ci, c) in a
        .get("channels")
        .and_then(Value::as_array)
        .cloned()
        .unwrap_or_default()
        .iter()
        .enumerate()
    {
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
        if node >= joint_of_node.len() {
            return err(
                format!("{cat}.target.node"),
                format!(
                    "refers to nodes[{node}], the file has {}",
                    joint_of_node.len()
                ),
            );
        }
        let Some(joint) = joint_of_node[node] else {
            warnings.push(format!(
                "{cat}: animates node {node}, which is not a joint of this skin: not in the clip"
            ));
            continue;
        };
        let si = accessor::req_usize(c, &cat, "sampler")?;
        let Some(sampler) = samplers.get(si) else {
            return err(
                format!("{cat}.sampler"),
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
            "LINEAR" => Interp::Linear,
            "STEP" => Interp::Step,
            "CUBICSPLINE" => Interp::Cubic,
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
        let per_key = if interp == Interp::Cubic { 3 } else { 1 };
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
            joint,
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

/// The frame spacing: the largest step that puts every key on a frame — the keys' own
/// spacing when they are evenly spaced, else a whole fraction of the smallest spacing
/// (a key 0.2 s after a run of 1/24 s steps gives 1/120 s) — but at least 1/240 s;
/// keys that fit no such grid are approximated by the frames around them.
fn frame_step(channels: &[Channel]) -> f64 {
    let mut times: Vec<f64> = channels
        .iter()
        .flat_map(|c| c.times.iter().copied())
        .collect();
    times.sort_by(f64::total_cmp);
    times.dedup_by(|b, a| (*b - *a).abs() < 1e-6);
    if times.len() < 2 {
        return 1.0 / 30.0;
    }
    let t0 = times[0];
    let span = times[times.len() - 1] - t0;
    let min_gap = times
        .windows(2)
        .map(|w| w[1] - w[0])
        .fold(f64::INFINITY, f64::min);
    for m in 1..=MAX_SUBDIVISION {
        // A step that divides the whole span into equal frames, near min_gap / m.
        let frames = (span / (min_gap / m as f64)).round().max(1.0);
        let h = span / frames;
        if h < 1.0 / 240.0 {
            break;
        }
        if times.iter().all(|&t| {
            let u = (t - t0) / h;
            (u - u.round()).abs() < 1e-3
        }) {
            return h;
        }
    }
    (min_gap).clamp(1.0 / 240.0, f64::INFINITY)
}

/// One clip per animation that moves any joint of `skin`.
pub(super) fn skin_clips(
    doc: &Value,
    buffers: &[Vec<u8>],
    nodes: &Nodes,
    skin: &Skin,
    warnings: &mut Vec<String>,
) -> Result<Vec<Animation>> {
    let mut joint_of_node = vec![None; nodes.local.len()];
    for (j, &n) in skin.joint_nodes.iter().enumerate() {
        joint_of_node[n] = Some(j);
    }
    let count = doc
        .get("animations")
        .and_then(Value::as_array)
        .map_or(0, Vec::len);
    let sk = &skin.skeleton;
    let j = sk.len();
    let mut out = Vec::new();
    for ai in 0..count {
        let chans = channels(doc, buffers, ai, &joint_of_node, warnings)?;
        if chans.is_empty() {
            continue;
        }
        let t0 = chans
            .iter()
            .map(|c| c.times[0])
            .fold(f64::INFINITY, f64::min);
        let t1 = chans
            .iter()
            .map(|c| c.times[c.times.len() - 1])
            .fold(f64::NEG_INFINITY, f64::max);
        let h = frame_step(&chans);
        let frames = ((t1 - t0) / h).round() as usize + 1;
        if frames.saturating_mul(j.max(1)) > MAX_SAMPLES {
            return err(
                format!("animations[{ai}]"),
                format!("{:.3} s sampled every {h:.6} s is {frames} frames of {j} joints: more than osteon samples ({MAX_SAMPLES} joint poses)", t1 - t0),
            );
        }
        let with_scale = chans.iter().any(|c| c.path == Path::Scale)
            || sk.rest().iter().any(|r| r.scale != Vec3::ONE);
        let mut rotations = Vec::with_capacity(frames * j);
        let mut translations = Vec::with_capacity(frames * j);
        let mut scales = Vec::with_capacity(if with_scale { frames * j } else { 0 });
        for f in 0..frames {
            let t = (t0 + f as f64 * h).min(t1);
            let start = rotations.len();
            rotations.extend(sk.rest().iter().map(|r| r.rotation));
            translations.extend(sk.rest().iter().map(|r| r.translation));
            if with_scale {
                scales.extend(sk.rest().iter().map(|r| r.scale));
            }
            for c in &chans {
                let v = c.eval(t);
                let i = start + c.joint;
                match c.path {
                    Path::Translation => translations[i] = v.truncate(),
                    Path::Rotation => rotations[i] = Quat::from_vec4(v).normalize(),
                    Path::Scale => scales[i] = v.truncate(),
                }
            }
        }
        let name = item(doc, "animations", ai, "animations")?
            .get("name")
            .and_then(Value::as_str)
            .map_or_else(|| format!("animation{ai}"), str::to_string);
        let bad = |e: crate::clip::ClipError| JsonError {
            at: format!("animations[{ai}]"),
            message: e.to_string(),
        };
        let mut clip = Clip::new(sk.clone(), h, rotations, translations).map_err(bad)?;
        if with_scale {
            clip = clip.with_scales(scales).map_err(bad)?;
        }
        if t0 != 0.0 {
            warnings.push(format!(
                "animations[{ai}] ('{name}') starts at {t0} s: the clip starts at its first key"
            ));
        }
        out.push(Animation { name, clip });
    }
    Ok(out)
}
