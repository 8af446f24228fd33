//! A clip carried onto another skeleton by joint names: each target joint takes the
//! world rotation its source joint makes away from the source's rest pose, after the
//! rest poses' difference is removed (the target's bones first turned onto the
//! source's rest directions), so that a T-pose clip plays on an A-pose character.
//!
//! For target joint t matched to source joint s, with `S_s(f)` the source's world
//! rotation at frame f, `S_s⁰` at rest, `T_t⁰` the target's at rest and `A_t` the
//! shortest rotation from the target's rest bone direction to the source's (both in
//! world space, bones towards the first matched child):
//!
//! `T_t(f) = S_s(f) (S_s⁰)⁻¹ A_t T_t⁰`,  local `L_t = T_parent(t)⁻¹ T_t`.
//!
//! Joints are matched by name, then by role ([`crate::skeletonize::humanoid::role_of`]:
//! `LeftUpLeg`, `lHip`, `thigh_l` and `mixamorig:LeftUpLeg` are one joint). Unmatched
//! target joints keep their rest rotation relative to their parent. The root's
//! travel is scaled by the ratio of the hips' heights above the feet.

use crate::clip::{Clip, ClipError};
use crate::pose::{forward_kinematics, rest_model};
use crate::skeleton::Skeleton;
use crate::skeletonize::humanoid::role_of;
use glam::{Mat4, Quat, Vec3};

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RetargetError {
    #[error("no joint of the clip matches the target's root '{0}' by name or role")]
    NoRoot(String),
    #[error(transparent)]
    Clip(#[from] ClipError),
}

/// The retargeted clip, and for each target joint the source joint it follows.
#[derive(Debug, Clone)]
pub struct Retargeted {
    pub clip: Clip,
    pub source_of: Vec<Option<usize>>,
}

/// Per target joint, the source joint of the same name, else of the same role.
pub fn match_joints(source: &Skeleton, target: &Skeleton) -> Vec<Option<usize>> {
    (0..target.len())
        .map(|t| {
            if target.is_end_site(t) {
                return None;
            }
            let name = target.name(t);
            source
                .find(name)
                .filter(|&s| !source.is_end_site(s))
                .or_else(|| {
                    let role = role_of(name)?;
                    (0..source.len())
                        .find(|&s| !source.is_end_site(s) && role_of(source.name(s)) == Some(role))
                })
        })
        .collect()
}

fn rotation(m: &Mat4) -> Quat {
    m.to_scale_rotation_translation().1.normalize()
}

/// How high joint `j` stands above the lowest joint of the rest pose.
fn height_above_feet(world: &[Mat4], j: usize) -> f32 {
    let low = world
        .iter()
        .map(|m| m.w_axis.y)
        .fold(f32::INFINITY, f32::min);
    world[j].w_axis.y - low
}

/// `clip` carried onto `target` (see the module doc).
pub fn retarget(clip: &Clip, target: &Skeleton) -> Result<Retargeted, RetargetError> {
    let source = clip.skeleton();
    let source_of = match_joints(source, target);
    let root = target.roots().next().unwrap_or(0);
    let Some(source_root) = source_of.get(root).copied().flatten() else {
        return Err(RetargetError::NoRoot(
            target.names().get(root).cloned().unwrap_or_default(),
        ));
    };
    let (s_rest, t_rest) = (rest_model(source), rest_model(target));
    let pos = |m: &Mat4| m.w_axis.truncate();
    // A_t: the target's rest bone turned onto the source's.
    let align: Vec<Quat> = (0..target.len())
        .map(|t| {
            let Some(s) = source_of[t] else {
                return Quat::IDENTITY;
            };
            let child = target
                .children(t)
                .find(|&c| source_of[c].is_some())
                .map(|c| (c, source_of[c].expect("matched")));
            let Some((tc, sc)) = child else {
                return Quat::IDENTITY;
            };
            let dt = (pos(&t_rest[tc]) - pos(&t_rest[t])).normalize_or_zero();
            let ds = (pos(&s_rest[sc]) - pos(&s_rest[s])).normalize_or_zero();
            if dt == Vec3::ZERO || ds == Vec3::ZERO {
                Quat::IDENTITY
            } else {
                Quat::from_rotation_arc(dt, ds)
            }
        })
        .collect();
    let scale = {
        let (hs, ht) = (
            height_above_feet(&s_rest, source_root),
            height_above_feet(&t_rest, root),
        );
        if hs > 0.0 && ht > 0.0 {
            ht / hs
        } else {
            1.0
        }
    };
    let frames = clip.num_frames();
    let n = target.len();
    let mut rotations = Vec::with_capacity(frames * n);
    let mut translations = Vec::with_capacity(frames * n);
    let mut s_world = vec![Mat4::IDENTITY; source.len()];
    let mut t_world = vec![Quat::IDENTITY; n];
    for f in 0..frames {
        forward_kinematics(source, clip.frame(f), &mut s_world)
            .expect("a clip's frames fit its skeleton");
        for t in 0..n {
            let parent = target.parent(t);
            let parent_world = parent.map_or(Quat::IDENTITY, |p| t_world[p]);
            let rest_local = target.rest()[t].rotation;
            t_world[t] = match source_of[t] {
                Some(s) => (rotation(&s_world[s])
                    * rotation(&s_rest[s]).inverse()
                    * align[t]
                    * rotation(&t_rest[t]))
                .normalize(),
                None => (parent_world * rest_local).normalize(),
            };
            let local = (parent_world.inverse() * t_world[t]).normalize();
            rotations.push(local);
            let offset = target.rest()[t].translation;
            translations.push(if parent.is_none() {
                if t == root {
                    offset + (pos(&s_world[source_root]) - pos(&s_rest[source_root])) * scale
                } else {
                    offset
                }
            } else {
                offset
            });
        }
    }
    let clip = Clip::new(target.clone(), clip.frame_time(), rotations, translations)?;
    Ok(Retargeted { clip, source_of })
}
