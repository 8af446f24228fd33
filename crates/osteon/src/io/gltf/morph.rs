//! Morph target weight animations (channels with the `weights` path): kept as tracks
//! of the meshes they drive, so that a file written back keeps its faces talking, and
//! resampled with the clips when those are trimmed or resampled.
//!
//! A track holds, per key, one weight per morph target (with CUBICSPLINE: in-tangents,
//! values and out-tangents, each one weight per target), as the specification lays out
//! the sampler's output.

use super::accessor::{self, err, item, opt_usize, Component, Result};
use super::animation::{parts, sampler, Interpolation};
use serde_json::Value;

/// One mesh's morph weights over time.
#[derive(Debug, Clone, PartialEq)]
pub struct WeightsTrack {
    /// Index into [`super::Gltf::meshes`] of the mesh it drives.
    pub mesh: usize,
    pub interpolation: Interpolation,
    pub times: Vec<f64>,
    /// `targets` weights a key (three times as many with CUBICSPLINE).
    pub values: Vec<f32>,
    pub targets: usize,
}

/// The morph weight tracks of one glTF animation, by the animation's name (clips of
/// the same animation carry the same name).
#[derive(Debug, Clone, PartialEq)]
pub struct MorphAnimation {
    pub name: String,
    pub tracks: Vec<WeightsTrack>,
}

impl WeightsTrack {
    fn value(&self, k: usize, i: usize) -> f32 {
        match self.interpolation {
            Interpolation::Cubic => self.values[(3 * k + 1) * self.targets + i],
            _ => self.values[k * self.targets + i],
        }
    }

    /// The weights at time `t` into `out` (`targets` long), clamped to the first and
    /// last keys.
    pub fn sample(&self, t: f64, out: &mut [f32]) {
        let n = self.times.len();
        let w = self.targets;
        if n == 1 || t <= self.times[0] || t >= self.times[n - 1] {
            let k = if n == 1 || t <= self.times[0] {
                0
            } else {
                n - 1
            };
            for (i, o) in out.iter_mut().enumerate().take(w) {
                *o = self.value(k, i);
            }
            return;
        }
        let k = self.times.partition_point(|&x| x <= t) - 1;
        let dt = self.times[k + 1] - self.times[k];
        let s = ((t - self.times[k]) / dt) as f32;
        for (i, o) in out.iter_mut().enumerate().take(w) {
            let (a, b) = (self.value(k, i), self.value(k + 1, i));
            *o = match self.interpolation {
                Interpolation::Step => a,
                Interpolation::Linear => a + s * (b - a),
                Interpolation::Cubic => {
                    let (s2, s3, d) = (s * s, s * s * s, dt as f32);
                    let out_k = self.values[(3 * k + 2) * w + i];
                    let in_k1 = self.values[(3 * (k + 1)) * w + i];
                    a * (2.0 * s3 - 3.0 * s2 + 1.0)
                        + out_k * d * (s3 - 2.0 * s2 + s)
                        + b * (-2.0 * s3 + 3.0 * s2)
                        + in_k1 * d * (s3 - s2)
                }
            };
        }
    }

    /// The track sampled at `times`, LINEAR between them; time `times[k]` of the new
    /// track is `times[k] - shift` (a trim moves its start to 0).
    pub fn resampled(&self, times: &[f64], shift: f64) -> WeightsTrack {
        let mut values = vec![0.0; times.len() * self.targets];
        for (k, &t) in times.iter().enumerate() {
            self.sample(t, &mut values[k * self.targets..(k + 1) * self.targets]);
        }
        WeightsTrack {
            mesh: self.mesh,
            interpolation: Interpolation::Linear,
            times: times.iter().map(|t| t - shift).collect(),
            values,
            targets: self.targets,
        }
    }
}

/// Every animation's morph weight tracks; `mesh_of_node[n]` is the mesh (index into
/// the file's meshes as osteon lists them) node `n` places, and `targets[m]` how many
/// morph targets mesh `m` has.
pub(super) fn morph_animations(
    doc: &Value,
    buffers: &[Vec<u8>],
    mesh_of_node: &[Option<usize>],
    targets: &[usize],
) -> Result<Vec<MorphAnimation>> {
    let count = doc
        .get("animations")
        .and_then(Value::as_array)
        .map_or(0, Vec::len);
    let mut out = Vec::new();
    for ai in 0..count {
        let (at, samplers, list) = parts(doc, ai)?;
        let mut tracks = Vec::new();
        for (ci, c) in list.iter().enumerate() {
            let cat = format!("{at}.channels[{ci}]");
            let target = c.get("target").cloned().unwrap_or(Value::Null);
            if target.get("path").and_then(Value::as_str) != Some("weights") {
                continue;
            }
            let Some(node) = opt_usize(&target, &format!("{cat}.target"), "node")? else {
                continue;
            };
            // A node without a mesh (or out of range: the clip reader says so) has no
            // weights to drive.
            let Some(mesh) = mesh_of_node.get(node).copied().flatten() else {
                continue;
            };
            let w = targets[mesh];
            if w == 0 {
                return err(
                    format!("{cat}.target.node"),
                    format!("animates the morph weights of node {node}, whose mesh has no morph targets"),
                );
            }
            let si = accessor::req_usize(c, &cat, "sampler")?;
            let (interpolation, times, oi) = sampler(doc, buffers, &samplers, si, &at, &cat)?;
            let d = accessor::read(
                doc,
                buffers,
                oi,
                &format!("{at}.samplers[{si}].output"),
                &["SCALAR"],
                &[
                    Component::F32,
                    Component::I8,
                    Component::U8,
                    Component::I16,
                    Component::U16,
                ],
            )?;
            let per_key = if interpolation == Interpolation::Cubic {
                3
            } else {
                1
            };
            if d.values.len() != times.len() * per_key * w {
                return err(
                    format!("accessors[{oi}].count"),
                    format!(
                        "{} weights for {} keys of {w} morph targets ({per_key} per key and target)",
                        d.values.len(),
                        times.len()
                    ),
                );
            }
            tracks.push(WeightsTrack {
                mesh,
                interpolation,
                times,
                values: d.values.iter().map(|&v| v as f32).collect(),
                targets: w,
            });
        }
        if !tracks.is_empty() {
            let name = item(doc, "animations", ai, "animations")?
                .get("name")
                .and_then(Value::as_str)
                .map_or_else(|| format!("animation{ai}"), str::to_string);
            out.push(MorphAnimation { name, tracks });
        }
    }
    Ok(out)
}

impl MorphAnimation {
    /// The tracks as a clip is edited by trimming to `start..end` seconds (clamped to
    /// the keys) and, with `fps`, resampling: time `start` becomes 0; with `fps`, keys
    /// every `1/fps` s up to one at or past the end (as [`crate::Clip::resample`]),
    /// otherwise the keys inside the interval and its two ends.
    pub fn edited(&self, start: f64, end: f64, fps: Option<f64>) -> MorphAnimation {
        let tracks = self
            .tracks
            .iter()
            .map(|t| {
                let last = t.times[t.times.len() - 1];
                let (s, e) = (start.max(0.0), end.min(last).max(start.max(0.0)));
                let times: Vec<f64> = match fps.filter(|f| f.is_finite() && *f > 0.0) {
                    Some(f) => {
                        let n = ((e - s) * f - 1e-3).ceil().max(0.0) as usize + 1;
                        (0..n).map(|k| s + k as f64 / f).collect()
                    }
                    None => std::iter::once(s)
                        .chain(t.times.iter().copied().filter(|&x| x > s && x < e))
                        .chain((e > s).then_some(e))
                        .collect(),
                };
                t.resampled(&times, s)
            })
            .collect();
        MorphAnimation {
            name: self.name.clone(),
            tracks,
        }
    }
}
