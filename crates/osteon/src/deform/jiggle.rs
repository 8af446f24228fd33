//! Secondary motion, "skin on springs": each vertex a damped spring pulled toward its
//! skinned position, so that soft parts (a belly, cheeks, a tail) lag, overshoot and
//! settle when the character accelerates or stops.
//!
//! The offset `u = x − y` of the vertex `x` from its skinned position `y` obeys
//!
//! `u'' = −ω² u − 2ζω u'`, with `u' = x' − y'`,
//!
//! between frames, where the skinned position is taken to move at the constant
//! velocity `(y₁ − y₀)/h` (so uniform motion carries the skin along undeformed, and
//! only accelerations make it jiggle). The step is the exact solution, the matrix
//! exponential of `A = [[0, 1], [−ω², −2ζω]]`:
//!
//! `e^{Ah} = e^{−ζωh} [c₁ I + c₂ (A + ζω I)]`, with `s² = ω²(ζ² − 1)` and
//! `c₁ = cosh(sh)`, `c₂ = sinh(sh)/s` (`cos` and `sin` when `s²` < 0, `1` and `h` at
//! `s = 0`),
//!
//! whose eigenvalues `e^{λh}` lie inside the unit circle for every `h` when `ζ > 0`:
//! stable at any frame time (1/240 to 1/24 s and beyond), the same motion at every
//! rate for a target moving linearly between frames, at rest when the target stops.
//! The vertex shows `y + s_v u`, `s_v` from a weight map in [0, 1]: weight 0, or an
//! infinite frequency (a stiff spring), gives the skinned mesh exactly.

use super::DeformError;
use crate::skin::SkinWeights;
use glam::Vec3;

/// The springs' frequency and damping, shared by every vertex.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JiggleOptions {
    /// Natural frequency in hertz (`ω = 2π f`); `f32::INFINITY` for rigid skin.
    pub frequency: f32,
    /// Damping ratio ζ > 0: below 1 overshoots, 1 is critical.
    pub damping: f32,
}

impl Default for JiggleOptions {
    fn default() -> Self {
        JiggleOptions {
            frequency: 3.0,
            damping: 0.25,
        }
    }
}

/// The springs' state, one per vertex, stepped frame by frame (no allocation).
#[derive(Debug, Clone)]
pub struct Jiggle {
    options: JiggleOptions,
    strength: Vec<f32>,
    /// `u = x − y` at the last frame.
    offset: Vec<Vec3>,
    /// `x'` at the last frame.
    velocity: Vec<Vec3>,
    /// `y` at the last frame.
    target: Vec<Vec3>,
    started: bool,
}

impl Jiggle {
    /// Springs for every vertex, `strength` (one per vertex, in [0, 1]) how much each
    /// shows its spring's offset.
    pub fn new(strength: Vec<f32>, options: JiggleOptions) -> Result<Jiggle, DeformError> {
        let JiggleOptions { frequency, damping } = options;
        let fine = frequency > 0.0 && damping > 0.0 && damping.is_finite();
        if !fine {
            return Err(DeformError::Fit(format!(
                "jiggle: frequency {frequency} and damping {damping} must be above 0 (damping finite)"
            )));
        }
        if let Some(v) = strength.iter().position(|s| !(0.0..=1.0).contains(s)) {
            return Err(DeformError::Fit(format!(
                "jiggle: vertex {v}'s strength {} is outside [0, 1]",
                strength[v]
            )));
        }
        let n = strength.len();
        Ok(Jiggle {
            options,
            strength,
            offset: vec![Vec3::ZERO; n],
            velocity: vec![Vec3::ZERO; n],
            target: vec![Vec3::ZERO; n],
            started: false,
        })
    }

    pub fn len(&self) -> usize {
        self.strength.len()
    }

    pub fn is_empty(&self) -> bool {
        self.strength.is_empty()
    }

    /// Forgets the motion: the next step starts at rest on its target.
    pub fn reset(&mut self) {
        self.started = false;
    }

    /// The springs' offsets `u` from the skinned positions at the last step.
    pub fn offsets(&self) -> &[Vec3] {
        &self.offset
    }

    /// Advances by `dt` seconds to the skinned positions `target`, writing the shown
    /// positions to `out`. The first step after [`Jiggle::new`] or [`Jiggle::reset`]
    /// starts at rest (`out` = `target`).
    pub fn step(&mut self, target: &[Vec3], dt: f32, out: &mut [Vec3]) -> Result<(), DeformError> {
        let n = self.len();
        for (what, len) in [
            ("jiggle targets", target.len()),
            ("jiggle output", out.len()),
        ] {
            if len != n {
                return Err(DeformError::Length {
                    what,
                    expected: n,
                    found: len,
                });
            }
        }
        if !(dt >= 0.0 && dt.is_finite()) {
            return Err(DeformError::Fit(format!("jiggle: time step {dt} s")));
        }
        if !self.started || self.options.frequency.is_infinite() {
            // At rest on the target (a stiff spring stays there).
            self.started = true;
            self.target.copy_from_slice(target);
            self.offset.fill(Vec3::ZERO);
            self.velocity.fill(Vec3::ZERO);
            out.copy_from_slice(target);
            if self.options.frequency.is_infinite() {
                // Its velocity is the target's.
                self.started = false;
            }
            return Ok(());
        }
        let e = propagator(self.options, dt as f64);
        let inv_dt = if dt > 0.0 { 1.0 / dt } else { 0.0 };
        for v in 0..n {
            let y = target[v];
            let vy = (y - self.target[v]) * inv_dt;
            let u = self.offset[v];
            let du = self.velocity[v] - vy;
            let u1 = u * e[0] + du * e[1];
            let du1 = u * e[2] + du * e[3];
            self.offset[v] = u1;
            self.velocity[v] = vy + du1;
            self.target[v] = y;
            out[v] = y + u1 * self.strength[v];
        }
        Ok(())
    }
}

/// `e^{Ah}` row-major (see the module's comment).
fn propagator(o: JiggleOptions, h: f64) -> [f32; 4] {
    let w = std::f64::consts::TAU * o.frequency as f64;
    let z = o.damping as f64;
    let g = w * w * (z * z - 1.0); // s²
    let x = g * h * h;
    let (c1, c2) = if x.abs() < 1e-6 {
        (1.0 + x / 2.0, h * (1.0 + x / 6.0))
    } else if g > 0.0 {
        let s = g.sqrt();
        ((s * h).cosh(), (s * h).sinh() / s)
    } else {
        let s = (-g).sqrt();
        ((s * h).cos(), (s * h).sin() / s)
    };
    let decay = (-z * w * h).exp();
    [
        (decay * (c1 + c2 * z * w)) as f32,
        (decay * c2) as f32,
        (decay * (-c2 * w * w)) as f32,
        (decay * (c1 - c2 * z * w)) as f32,
    ]
}

/// A weight map from joints: each vertex's strength is its skin weights times the
/// strength given to each joint (`(joint, strength)` pairs; others 0), clamped to
/// [0, 1]: a tail's joints at 1 make the tail sway and nothing else.
pub fn strength_from_joints(weights: &SkinWeights, joints: &[(usize, f32)]) -> Vec<f32> {
    (0..weights.num_vertices())
        .map(|v| {
            weights
                .vertex(v)
                .map(|(j, w)| w * joints.iter().find(|x| x.0 == j).map_or(0.0, |x| x.1))
                .sum::<f32>()
                .clamp(0.0, 1.0)
        })
        .collect()
}

/// A default weight map for a character nobody painted: the soft parts by joint name.
/// Joints named for soft tissue (belly, breast, cheek, jiggle, or a tail, whose later
/// joints swing more) at 1, a humanoid's spine (the belly's bone, by
/// [`crate::skeletonize::humanoid::role_of`]) at 0.5, everything else 0; then
/// [`strength_from_joints`].
pub fn soft_parts(skeleton: &crate::skeleton::Skeleton, weights: &SkinWeights) -> Vec<f32> {
    let names = skeleton.names();
    let mut joints = Vec::new();
    for (j, name) in names.iter().enumerate() {
        let lower = name.to_ascii_lowercase();
        let soft = ["belly", "breast", "cheek", "jiggle"]
            .iter()
            .any(|w| lower.contains(w));
        let strength = if soft {
            1.0
        } else if lower.contains("tail") {
            // Deeper in the tail, freer.
            let mut depth = 0;
            let mut k = skeleton.parent(j);
            while let Some(p) = k.filter(|&p| names[p].to_ascii_lowercase().contains("tail")) {
                depth += 1;
                k = skeleton.parent(p);
            }
            (0.5 + 0.25 * depth as f32).min(1.0)
        } else if crate::skeletonize::humanoid::role_of(name) == Some("Spine") {
            0.5
        } else {
            continue;
        };
        joints.push((j, strength));
    }
    strength_from_joints(weights, &joints)
}
