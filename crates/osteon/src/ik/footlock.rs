//! Feet that stay planted: contacts found from each foot's height and speed, and the
//! foot pinned where it landed during each by two-bone IK on its leg.
//!
//! Contacts: with `H` the skeleton's rest height, the ground the lowest the foot goes
//! in the clip, a contact starts when the foot is within `0.04 H` of the ground and
//! moves slower than `0.2 H/s`, and ends when it rises above `0.07 H` or moves faster
//! than `0.4 H/s` (hysteresis: no flicker at the thresholds; a heel lifting ends the
//! contact, and a foot skating at the speed of a root 15 % too fast still makes one);
//! contacts shorter than 3
//! frames are dropped. During a contact the foot's target is the place it landed, and
//! over `blend` seconds before and after it the target eases from the foot's own path
//! to the pin and back (smoothstep), so that the leg does not jump. Each leg is solved
//! by [`super::two_bone`] with its knee as the pole (the bend keeps its plane), and the
//! foot joint keeps its world rotation (the sole stays as it was). Only the hip, knee
//! and foot joints of the legs change.
//!
//! Sliding is the foot's horizontal path length during a contact: what a retargeted or
//! edited clip whose root moves too far a step shows, and what pinning removes, but
//! where the pin lies beyond the leg's reach (the leg is then stretched towards it).

use super::two_bone::TwoBoneOptions;
use super::{Base, Chain, ChainSolver, IkError, SolveOptions};
use crate::clip::Clip;
use crate::math::smoothstep;
use crate::skeleton::Skeleton;
use glam::Vec3;

/// One contact of one foot: frames `start..=end`, and how far the foot slid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact {
    pub foot: usize,
    pub start: usize,
    pub end: usize,
    /// Horizontal path length of the foot during the contact, before and after.
    pub sliding_before: f32,
    pub sliding_after: f32,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FootlockOptions {
    /// Seconds over which the pin eases in before a contact and out after it.
    pub blend: f64,
}

impl Default for FootlockOptions {
    fn default() -> Self {
        FootlockOptions { blend: 0.1 }
    }
}

/// The feet of a skeleton: joints named `…foot` or `…ankle` (the two lowest), else by
/// shape, in each leg the lowest joint whose bone from its parent points mostly down
/// (an ankle, not a toe). Each needs a parent and a grandparent (knee and hip).
pub fn find_feet(skeleton: &Skeleton) -> Vec<usize> {
    let pos = crate::rig::rest_positions(skeleton);
    let leg = |j: usize| {
        skeleton
            .parent(j)
            .and_then(|p| skeleton.parent(p))
            .is_some()
    };
    let mut named: Vec<usize> = (0..skeleton.len())
        .filter(|&j| !skeleton.is_end_site(j) && leg(j))
        .filter(|&j| {
            let n = skeleton.name(j).to_ascii_lowercase();
            n.ends_with("foot") || n.ends_with("ankle")
        })
        .collect();
    named.sort_by(|&a, &b| pos[a].y.total_cmp(&pos[b].y));
    if named.len() >= 2 {
        named.truncate(2);
        return named;
    }
    let mut down: Vec<usize> = (0..skeleton.len())
        .filter(|&j| !skeleton.is_end_site(j) && leg(j))
        .filter(|&j| {
            let p = skeleton.parent(j).expect("a leg joint has a parent");
            let bone = pos[j] - pos[p];
            -bone.y > 0.7 * bone.length()
        })
        .collect();
    down.sort_by(|&a, &b| pos[a].y.total_cmp(&pos[b].y));
    let mut feet: Vec<usize> = Vec::new();
    for j in down {
        let hip = |f: usize| {
            skeleton
                .parent(skeleton.parent(f).expect("knee"))
                .expect("hip")
        };
        if feet
            .iter()
            .all(|&f| hip(f) != hip(j) && skeleton.chain(f, j).is_some_and(|c| c.len() > 3))
        {
            feet.push(j);
        }
        if feet.len() == 2 {
            break;
        }
    }
    feet
}

/// The height the contact thresholds are fractions of: the rest pose's height (a
/// quarter of its box's diagonal, for a skeleton lying down).
pub fn contact_height(skeleton: &Skeleton) -> f32 {
    let rest = crate::rig::rest_positions(skeleton);
    let Some(&first) = rest.first() else {
        return 1e-6;
    };
    let (lo, hi) = rest
        .iter()
        .fold((first, first), |(a, b), &q| (a.min(q), b.max(q)));
    (hi.y - lo.y).max((hi - lo).length() * 0.25).max(1e-6)
}

/// The contacts `(first, last frame)` of a foot over its path `p` (one position a
/// frame, `dt` apart), with `height` from [`contact_height`].
pub fn contacts(p: &[Vec3], dt: f64, height: f32) -> Vec<(usize, usize)> {
    let n = p.len();
    if n < 3 {
        return Vec::new();
    }
    let ground = p.iter().map(|q| q.y).fold(f32::INFINITY, f32::min);
    let speed = |f: usize| {
        let (a, b) = (f.saturating_sub(1), (f + 1).min(n - 1));
        p[b].distance(p[a]) / ((b - a) as f64 * dt) as f32
    };
    let (h_on, h_off, v_on, v_off) = (0.04 * height, 0.07 * height, 0.2 * height, 0.4 * height);
    let mut out = Vec::new();
    let mut start = None;
    for f in 0..n {
        let (h, v) = (p[f].y - ground, speed(f));
        match start {
            None if h < h_on && v < v_on => start = Some(f),
            Some(s) if h > h_off || v > v_off => {
                if f - s >= 3 {
                    out.push((s, f - 1));
                }
                start = None;
            }
            _ => {}
        }
    }
    if let Some(s) = start.filter(|&s| n - s >= 3) {
        out.push((s, n - 1));
    }
    out
}

fn sliding(p: &[Vec3]) -> f32 {
    p.windows(2)
        .map(|w| ((w[1] - w[0]) * Vec3::new(1.0, 0.0, 1.0)).length())
        .sum()
}

/// The clip with its feet pinned during their contacts, and the contacts with their
/// sliding before and after. `feet`: the foot joints (each with a knee and a hip
/// above it); `None`: [`find_feet`].
pub fn footlock(
    clip: &Clip,
    feet: Option<&[usize]>,
    options: &FootlockOptions,
) -> Result<(Clip, Vec<Contact>), IkError> {
    footlock_where(clip, feet, options, None)
}

/// [`footlock`] with the pins' weight at frame `f` scaled by `strength[f]` (0 to 1):
/// frames of strength 0 are left exactly as they are. What a motion graph's walk uses
/// to plant the feet through its blends alone.
pub fn footlock_where(
    clip: &Clip,
    feet: Option<&[usize]>,
    options: &FootlockOptions,
    strength: Option<&[f32]>,
) -> Result<(Clip, Vec<Contact>), IkError> {
    let sk = clip.skeleton();
    let feet: Vec<usize> = match feet {
        Some(f) => f.to_vec(),
        None => find_feet(sk),
    };
    let (frames, j) = (clip.num_frames(), sk.len());
    let height = contact_height(sk);
    let mut world = vec![Vec3::ZERO; frames * j];
    clip.world_positions(0..frames, &mut world)
        .map_err(|_| IkError::PoseSize {
            expected: j,
            found: 0,
        })?;
    let path =
        |w: &[Vec3], foot: usize| -> Vec<Vec3> { (0..frames).map(|f| w[f * j + foot]).collect() };
    let mut out = clip.clone();
    let mut found = Vec::new();
    let blend = (options.blend / clip.frame_time()).round().max(0.0) as usize;
    for &foot in &feet {
        let knee = sk.parent(foot).ok_or(IkError::NotTwoBones(1))?;
        let hip = sk.parent(knee).ok_or(IkError::NotTwoBones(2))?;
        let mut solver = ChainSolver::new(sk, Chain::new(sk, hip, foot)?, None)?;
        let p = path(&world, foot);
        let cs = contacts(&p, clip.frame_time(), height);
        // Per frame: the pin's weight and place (the nearest contact wins).
        let mut weight = vec![0.0f32; frames];
        let mut pin = vec![Vec3::ZERO; frames];
        for &(s, e) in &cs {
            let at = p[s];
            let from = s.saturating_sub(blend);
            let to = (e + blend).min(frames - 1);
            for f in from..=to {
                let w = if f < s {
                    smoothstep((f + blend - s) as f32 / blend.max(1) as f32)
                } else if f > e {
                    smoothstep((e + blend - f) as f32 / blend.max(1) as f32)
                } else {
                    1.0
                };
                if w > weight[f] {
                    weight[f] = w;
                    pin[f] = at;
                }
            }
        }
        if let Some(st) = strength {
            for (w, s) in weight.iter_mut().zip(st) {
                *w *= s.clamp(0.0, 1.0);
            }
        }
        for f in 0..frames {
            if weight[f] <= 0.0 {
                continue;
            }
            let target = p[f].lerp(pin[f], weight[f]);
            let fr = out.frame(f);
            let pose = crate::pose::Pose {
                rotations: fr.rotations.to_vec(),
                translations: fr.translations.to_vec(),
                scales: Vec::new(),
            };
            let base: Base = solver.base(sk, &pose);
            let mut local = [
                pose.rotations[hip],
                pose.rotations[knee],
                pose.rotations[foot],
            ];
            // The foot's world rotation before, to keep the sole as it was.
            let before = base.rotation * local[0] * local[1] * local[2];
            let knee_at = world[f * j + knee];
            let o = TwoBoneOptions {
                pole: Some(knee_at),
                softness: 0.0,
            };
            solver.solve_two_bone(&base, &mut local, target, &o, &SolveOptions::default())?;
            local[2] = ((base.rotation * local[0] * local[1]).inverse() * before).normalize();
            let r = out.rotations_mut();
            r[f * j + hip] = local[0];
            r[f * j + knee] = local[1];
            r[f * j + foot] = local[2];
        }
        for (s, e) in cs {
            found.push(Contact {
                foot,
                start: s,
                end: e,
                sliding_before: sliding(&p[s..=e]),
                sliding_after: 0.0,
            });
        }
    }
    let mut after = vec![Vec3::ZERO; frames * j];
    out.world_positions(0..frames, &mut after)
        .map_err(|_| IkError::PoseSize {
            expected: j,
            found: 0,
        })?;
    for c in &mut found {
        let p = path(&after, c.foot);
        c.sliding_after = sliding(&p[c.start..=c.end]);
    }
    Ok((out, found))
}
