//! Putting a skeleton where its mesh is: a check that they overlap (the usual mistake
//! is a skeleton in centimetres and a mesh in metres, or one at the origin and the
//! other not), and a fit that scales and moves the skeleton into the mesh's box.

use crate::clip::Clip;
use crate::mesh::Mesh;
use crate::skeleton::Skeleton;
use glam::Vec3;

/// Whether the skeleton sits in the mesh: most joints (`joint_positions`, model space)
/// in the mesh's box grown by a fifth, and the skeleton's largest extent between 0.4
/// and 1.5 times the mesh's. `Err` says what is off, for the message.
pub fn check_overlap(mesh: &Mesh, joint_positions: &[Vec3]) -> Result<(), String> {
    let Some((lo, hi)) = mesh.bounds() else {
        return Err("the mesh has no vertices".into());
    };
    let margin = (hi - lo) * 0.2;
    let inside = joint_positions
        .iter()
        .filter(|p| p.cmpge(lo - margin).all() && p.cmple(hi + margin).all())
        .count();
    let (jlo, jhi) = joint_positions.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(a, b), &p| (a.min(p), b.max(p)),
    );
    let ratio = (jhi - jlo).max_element() / (hi - lo).max_element().max(f32::MIN_POSITIVE);
    if inside * 2 >= joint_positions.len() && (0.4..=1.5).contains(&ratio) {
        return Ok(());
    }
    Err(format!(
        "{inside} of {} joints lie in the mesh's box and the skeleton is {ratio:.3} times the mesh's size: the mesh spans {:.3?} to {:.3?} (height {:.3}), the skeleton {:.3?} to {:.3?} (height {:.3})",
        joint_positions.len(),
        lo.to_array(),
        hi.to_array(),
        hi.y - lo.y,
        jlo.to_array(),
        jhi.to_array(),
        jhi.y - jlo.y
    ))
}

/// The scale and offset that put the joints' box into the mesh's: heights matched (Y
/// up), centres aligned. Apply with [`Skeleton::scaled`] then moving the roots.
pub fn fit(mesh: &Mesh, joint_positions: &[Vec3]) -> (f32, Vec3) {
    let Some((lo, hi)) = mesh.bounds() else {
        return (1.0, Vec3::ZERO);
    };
    let (jlo, jhi) = joint_positions.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(a, b), &p| (a.min(p), b.max(p)),
    );
    let h = (jhi - jlo).y.max((jhi - jlo).max_element() * 1e-3);
    // Joints stop short of the skin: fit them to 90 % of the mesh's height.
    let s = if h > 0.0 { 0.9 * (hi - lo).y / h } else { 1.0 };
    let delta = (lo + hi) * 0.5 - (jlo + jhi) * 0.5 * s;
    (s, delta)
}

/// The clip (and its skeleton) scaled by `s` and moved by `delta`: roots' rest
/// translations and per-frame translations shifted.
pub fn fitted_clip(clip: &Clip, s: f32, delta: Vec3) -> Clip {
    let mut c = clip.scaled(s);
    c.move_roots(delta);
    c
}

/// The skeleton scaled by `s` and its roots moved by `delta`.
pub fn fitted_skeleton(skeleton: &Skeleton, s: f32, delta: Vec3) -> Skeleton {
    skeleton.scaled(s).moved(delta)
}
