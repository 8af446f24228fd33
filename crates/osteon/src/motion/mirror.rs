//! A clip mirrored left to right (the reflection `x ↦ -x` of model space): a captured
//! turn to the left becomes a turn to the right, so that a motion-matching database
//! of left turns steers both ways.
//!
//! A reflection is not a rotation, but conjugating one by it is: with
//! `M = diag(-1, 1, 1)`, `M R(q) M` is the rotation of `q' = (w, x, -y, -z)`. BVH joint
//! frames are the model's axes in the rest pose, so every local rotation mirrors by
//! that formula once the left and right joints swap their channels, and the root's
//! translation by `(-x, y, z)`. Joints pair by name (`lAnkle`/`rAnkle`,
//! `LeftFoot`/`RightFoot`, `hand_l`/`hand_r`, `Hand.L`/`Hand.R`); a joint without a
//! partner (the spine) is its own. Bones keep the clip's own lengths: a rig that is not
//! symmetric keeps each side's offsets.

use crate::clip::Clip;
use crate::skeleton::Skeleton;
use glam::{Quat, Vec3};

/// Which side a joint name says, and the name of its partner on the other side.
pub fn partner_name(name: &str) -> Option<(Side, String)> {
    // (left marker, right marker, where it must be: prefix, suffix or anywhere).
    const PAIRS: [(&str, &str, Place); 10] = [
        ("Left", "Right", Place::Anywhere),
        ("left", "right", Place::Anywhere),
        ("LEFT", "RIGHT", Place::Anywhere),
        ("_l", "_r", Place::Suffix),
        ("_L", "_R", Place::Suffix),
        (".l", ".r", Place::Suffix),
        (".L", ".R", Place::Suffix),
        ("l", "r", Place::CamelPrefix),
        ("L", "R", Place::CamelPrefix),
        ("L_", "R_", Place::Prefix),
    ];
    for (l, r, place) in PAIRS {
        for (side, from, to) in [(Side::Left, l, r), (Side::Right, r, l)] {
            let hit = match place {
                Place::Anywhere => name.contains(from),
                Place::Suffix => name.ends_with(from),
                Place::Prefix => name.starts_with(from),
                // `lAnkle`: the marker, then a capital.
                Place::CamelPrefix => {
                    name.starts_with(from)
                        && name[from.len()..]
                            .chars()
                            .next()
                            .is_some_and(|c| c.is_ascii_uppercase())
                }
            };
            if hit {
                let other = match place {
                    Place::Anywhere => name.replacen(from, to, 1),
                    Place::Suffix => format!("{}{to}", &name[..name.len() - from.len()]),
                    Place::Prefix | Place::CamelPrefix => format!("{to}{}", &name[from.len()..]),
                };
                return Some((side, other));
            }
        }
    }
    None
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    Left,
    Right,
}

#[derive(Clone, Copy)]
enum Place {
    Anywhere,
    Suffix,
    Prefix,
    CamelPrefix,
}

/// Each joint's mirror partner (itself when it has none); `None` when the pairing
/// does not respect the hierarchy (a partner's parent is not the parent's partner).
pub fn partners(skeleton: &Skeleton) -> Option<Vec<usize>> {
    let map: Vec<usize> = (0..skeleton.len())
        .map(|j| {
            partner_name(skeleton.name(j))
                .and_then(|(_, other)| skeleton.find(&other))
                .unwrap_or(j)
        })
        .collect();
    for (j, &m) in map.iter().enumerate() {
        if map[m] != j || skeleton.parent(j).map(|p| map[p]) != skeleton.parent(m) {
            return None;
        }
    }
    Some(map)
}

/// `q` conjugated by the reflection `x ↦ -x`.
pub fn mirror_rotation(q: Quat) -> Quat {
    Quat::from_xyzw(q.x, -q.y, -q.z, q.w)
}

pub fn mirror_point(p: Vec3) -> Vec3 {
    Vec3::new(-p.x, p.y, p.z)
}

/// `clip` mirrored left to right; `None` when its joints do not pair up.
pub fn mirrored(clip: &Clip) -> Option<Clip> {
    let sk = clip.skeleton();
    let map = partners(sk)?;
    let n = sk.len();
    let mut rot = Vec::with_capacity(clip.rotations().len());
    let mut tr = Vec::with_capacity(clip.translations().len());
    for f in 0..clip.num_frames() {
        let p = clip.frame(f);
        for (j, &m) in map.iter().enumerate() {
            rot.push(mirror_rotation(p.rotations[m]));
            // Roots move in model space and mirror; the other joints keep their own
            // bone (the rig's offsets on each side).
            tr.push(if sk.parent(j).is_none() {
                mirror_point(p.translations[m])
            } else {
                p.translations[j]
            });
        }
    }
    debug_assert_eq!(rot.len(), clip.num_frames() * n);
    Clip::new(sk.clone(), clip.frame_time(), rot, tr).ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_pair_up() {
        let other = |s: &str| partner_name(s).map(|(_, o)| o);
        assert_eq!(other("lAnkle").as_deref(), Some("rAnkle"));
        assert_eq!(other("rHip").as_deref(), Some("lHip"));
        assert_eq!(other("LeftUpLeg").as_deref(), Some("RightUpLeg"));
        assert_eq!(other("hand_r").as_deref(), Some("hand_l"));
        assert_eq!(other("Hand.L").as_deref(), Some("Hand.R"));
        assert_eq!(other("L_foot").as_deref(), Some("R_foot"));
        assert_eq!(other("lowerback"), None);
        assert_eq!(other("Spine"), None);
        assert_eq!(other("RootJoint"), None);
    }

    #[test]
    fn the_conjugated_rotation_is_the_reflected_one() {
        // M R(q) M v == R(q') v for random q and v.
        let mut s = 7u64;
        let mut r = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0
        };
        for _ in 0..200 {
            let q = Quat::from_xyzw(r(), r(), r(), r()).normalize();
            let v = Vec3::new(r(), r(), r());
            let want = mirror_point(q * mirror_point(v));
            assert!((mirror_rotation(q) * v - want).length() < 1e-5);
        }
    }
}
