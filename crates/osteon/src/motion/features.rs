//! The motion-matching database (Clavet 2016, in the layout of Holden's open
//! implementation): a row of features a frame, what a controller compares with what
//! it wants, so that the best next stretch of capture is a nearest-neighbour search.
//!
//! Everything is in the frame's *character space*: the root projected on the floor,
//! turned to the body's facing (the horizontal perpendicular to the line between the
//! hips, `f = (h_left - h_right) × Y`, averaged over ±0.1 s so that the pelvis' sway
//! in a walk does not steer it). A row holds
//!
//! | group                | values                                     | weight |
//! |----------------------|--------------------------------------------|--------|
//! | foot positions       | left and right foot, 3 + 3                 | 0.75   |
//! | foot velocities      | left and right foot, 3 + 3                 | 1      |
//! | hip velocity         | the root joint, 3                          | 1      |
//! | trajectory positions | the character `h` frames on, x z, 3 horizons | 1      |
//! | trajectory directions| its facing `h` frames on, x z, 3 horizons  | 1.5    |
//!
//! 27 values; horizons past the clip's end carry its last steps on. Each value is centred
//! on its mean over the database and divided by its group's spread (the mean of the
//! group's standard deviations) over the weight, `x' = w (x - μ) / σ_group`: groups
//! weigh what the weights say whatever their units, and a value keeps its relation to
//! the others of its group (a foot's x and z are not stretched apart).
//!
//! The last `margin` frames of each clip get no row: a controller that lands there
//! would have to search again at once.

use super::align::FloorAlign;
use super::search::SearchIndex;
use super::MotionError;
use crate::clip::Clip;
use crate::skeleton::Skeleton;
use glam::{Quat, Vec3};

/// Values a row.
pub const FEATURES: usize = 27;

/// The groups of a row: name, first value, count.
pub const GROUPS: [(&str, usize, usize); 5] = [
    ("foot positions", 0, 6),
    ("foot velocities", 6, 6),
    ("hip velocity", 12, 3),
    ("trajectory positions", 15, 6),
    ("trajectory directions", 21, 6),
];

#[derive(Debug, Clone, PartialEq)]
pub struct MatchingOptions {
    /// The frame rate the clips are resampled to (`None`: as they are, one rate).
    pub fps: Option<f64>,
    /// Frames ahead of the trajectory samples.
    pub horizons: [usize; 3],
    /// A weight a group, in the order of [`GROUPS`].
    pub weights: [f32; 5],
    /// Frames at the end of each clip without a row.
    pub margin: usize,
    /// Each clip mirrored left to right as well (a left turn gives a right turn).
    pub mirror: bool,
}

impl Default for MatchingOptions {
    fn default() -> Self {
        MatchingOptions {
            fps: Some(60.0),
            horizons: [20, 40, 60],
            weights: [0.75, 1.0, 1.0, 1.0, 1.5],
            margin: 20,
            mirror: false,
        }
    }
}

/// The joints the features read: the root, the feet and the legs' tops.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Body {
    pub root: usize,
    /// Left, right.
    pub feet: [usize; 2],
    pub hips: [usize; 2],
}

impl Body {
    /// The feet of [`crate::ik::footlock::find_feet`], sided by their names (or, for
    /// names that say no side, by the rest pose: a character faces +Z, its left at +X);
    /// each leg's top is the foot's grandparent.
    pub fn find(skeleton: &Skeleton) -> Result<Body, MotionError> {
        let feet = crate::ik::footlock::find_feet(skeleton);
        let [a, b] = feet[..] else {
            return Err(MotionError::Body(format!(
                "found {} feet (joints named ...Foot or ...Ankle under a knee and a hip), need two",
                feet.len()
            )));
        };
        let side = |j: usize| super::mirror::partner_name(skeleton.name(j)).map(|(s, _)| s);
        let left_first = match (side(a), side(b)) {
            (Some(super::mirror::Side::Left), _) | (_, Some(super::mirror::Side::Right)) => true,
            (Some(_), _) | (_, Some(_)) => false,
            _ => {
                let pos = crate::rig::rest_positions(skeleton);
                pos[a].x > pos[b].x
            }
        };
        let feet = if left_first { [a, b] } else { [b, a] };
        let top = |f: usize| {
            skeleton
                .parent(f)
                .and_then(|k| skeleton.parent(k))
                .expect("find_feet gives feet under a knee and a hip")
        };
        let root = skeleton.roots().next().ok_or(MotionError::NoClips)?;
        Ok(Body {
            root,
            feet,
            hips: [top(feet[0]), top(feet[1])],
        })
    }
}

/// Each frame's character space (root on the floor, turned to the facing), from the
/// joints' model positions `pos` (`frames × joints`).
pub fn character_frames(pos: &[Vec3], joints: usize, body: &Body, dt: f64) -> Vec<FloorAlign> {
    let n = pos.len() / joints;
    let lateral: Vec<Vec3> = (0..n)
        .map(|f| {
            let p = &pos[f * joints..(f + 1) * joints];
            let l = p[body.hips[0]] - p[body.hips[1]];
            Vec3::new(l.x, 0.0, l.z)
        })
        .collect();
    let half = ((0.1 / dt).round() as usize).max(1);
    (0..n)
        .map(|f| {
            let (a, b) = (f.saturating_sub(half), (f + half).min(n - 1));
            let l: Vec3 = lateral[a..=b].iter().sum();
            // l × Y = (-l.z, 0, l.x): with the left hip along +X the facing is +Z.
            let facing = Vec3::new(-l.z, 0.0, l.x);
            let root = pos[f * joints + body.root];
            FloorAlign {
                angle: facing.x.atan2(facing.z),
                x: root.x,
                z: root.z,
            }
        })
        .collect()
}

/// `c⁻¹ p` for a character space `c`.
pub fn to_local(c: &FloorAlign, p: Vec3) -> Vec3 {
    Quat::from_rotation_y(-c.angle) * (p - Vec3::new(c.x, 0.0, c.z))
}

/// The raw features of every frame of one clip (`pos`: its model positions; `chars`:
/// its character spaces) into `out` (`frames × FEATURES`).
fn clip_features(
    pos: &[Vec3],
    joints: usize,
    chars: &[FloorAlign],
    body: &Body,
    horizons: &[usize; 3],
    dt: f64,
    out: &mut Vec<f32>,
) {
    let n = chars.len();
    let at = |f: usize, j: usize| pos[f * joints + j];
    let velocity = |f: usize, j: usize| {
        let (a, b) = if f + 1 < n { (f, f + 1) } else { (f - 1, f) };
        (at(b, j) - at(a, j)) / dt as f32
    };
    for f in 0..n {
        let c = &chars[f];
        let turn = Quat::from_rotation_y(-c.angle);
        for &j in &body.feet {
            out.extend_from_slice(&to_local(c, at(f, j)).to_array());
        }
        for &j in &body.feet {
            out.extend_from_slice(&(turn * velocity(f, j)).to_array());
        }
        out.extend_from_slice(&(turn * velocity(f, body.root)).to_array());
        for &h in horizons {
            let g = future(chars, f + h);
            let p = to_local(c, Vec3::new(g.x, 0.0, g.z));
            out.extend_from_slice(&[p.x, p.z]);
        }
        for &h in horizons {
            let g = future(chars, f + h);
            let d = Vec3::new((g.angle - c.angle).sin(), 0.0, (g.angle - c.angle).cos());
            out.extend_from_slice(&[d.x, d.z]);
        }
    }
}

/// The character space at frame `g` of a clip, past its end carried on at the pace
/// of its last 10 frames (captured clips are short: a second of walk clamped at its
/// end would read as a stop).
fn future(chars: &[FloorAlign], g: usize) -> FloorAlign {
    let last = chars.len() - 1;
    if g <= last {
        return chars[g];
    }
    let m = last.min(10);
    if m == 0 {
        return chars[last];
    }
    let (a, b) = (&chars[last - m], &chars[last]);
    let extra = (g - last) as f32 / m as f32;
    let turn = super::align::angle_diff(b.angle, a.angle);
    FloorAlign {
        angle: b.angle + turn * extra,
        x: b.x + (b.x - a.x) * extra,
        z: b.z + (b.z - a.z) * extra,
    }
}

/// A feature database over clips of one skeleton at one frame rate.
#[derive(Debug, Clone)]
pub struct MatchingDatabase {
    pub frame_time: f64,
    pub options: MatchingOptions,
    pub body: Body,
    /// The clips the rows come from (resampled, mirrored copies after the originals).
    pub clips: Vec<Clip>,
    /// Where each clip's frames start in the global numbering, and the end.
    pub starts: Vec<usize>,
    /// Each global frame's character space.
    pub characters: Vec<FloorAlign>,
    /// The normalised features, `rows × FEATURES`.
    pub features: Vec<f32>,
    /// Each row's global frame.
    pub rows: Vec<usize>,
    /// Where each clip's rows start, and the end.
    pub row_starts: Vec<usize>,
    /// `x' = (x - mean) / scale`.
    pub mean: [f32; FEATURES],
    pub scale: [f32; FEATURES],
    pub index: SearchIndex,
}

impl MatchingDatabase {
    /// The database of `clips` (resampled to `options.fps`, mirrored copies added with
    /// `options.mirror`).
    pub fn new(clips: &[Clip], options: &MatchingOptions) -> Result<MatchingDatabase, MotionError> {
        let mut clips = super::graph::same_rig(clips, options.fps)?;
        if options.mirror {
            let mirrored: Vec<Clip> = clips
                .iter()
                .map(|c| {
                    super::mirror::mirrored(c).ok_or_else(|| {
                        MotionError::Body(
                            "the joints do not pair up left and right by name: cannot mirror"
                                .into(),
                        )
                    })
                })
                .collect::<Result<_, _>>()?;
            clips.extend(mirrored);
        }
        let sk = clips[0].skeleton();
        let body = Body::find(sk)?;
        let dt = clips[0].frame_time();
        let joints = sk.len();
        let (mut starts, mut row_starts) = (vec![0], vec![0]);
        let (mut characters, mut raw, mut rows) = (Vec::new(), Vec::new(), Vec::new());
        for (i, c) in clips.iter().enumerate() {
            let n = c.num_frames();
            if n <= options.margin + 1 {
                return Err(MotionError::Short {
                    clip: i,
                    frames: n,
                    window: options.margin + 1,
                });
            }
            let mut pos = vec![Vec3::ZERO; n * joints];
            c.world_positions(0..n, &mut pos)?;
            let chars = character_frames(&pos, joints, &body, dt);
            let mut all = Vec::with_capacity(n * FEATURES);
            clip_features(&pos, joints, &chars, &body, &options.horizons, dt, &mut all);
            // At least the last frame has no row: playing a row always has a next frame.
            let keep = n - options.margin.max(1);
            raw.extend_from_slice(&all[..keep * FEATURES]);
            let first = *starts.last().unwrap();
            rows.extend(first..first + keep);
            row_starts.push(rows.len());
            characters.extend(chars);
            starts.push(first + n);
        }
        let (mean, scale) = normalisation(&raw, &options.weights);
        for row in raw.chunks_exact_mut(FEATURES) {
            for d in 0..FEATURES {
                row[d] = (row[d] - mean[d]) / scale[d];
            }
        }
        let index = SearchIndex::new(&raw, FEATURES);
        Ok(MatchingDatabase {
            frame_time: dt,
            options: options.clone(),
            body,
            clips,
            starts,
            characters,
            features: raw,
            rows,
            row_starts,
            mean,
            scale,
            index,
        })
    }

    pub fn len(&self) -> usize {
        self.rows.len()
    }

    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// Row `i`'s normalised features.
    pub fn row(&self, i: usize) -> &[f32] {
        &self.features[i * FEATURES..(i + 1) * FEATURES]
    }

    /// The clip and frame of global frame `f`.
    pub fn locate(&self, f: usize) -> (usize, usize) {
        super::locate(&self.starts, f)
    }

    /// The clip and frame of row `i`.
    pub fn frame(&self, i: usize) -> (usize, usize) {
        self.locate(self.rows[i])
    }

    /// The row of a clip's frame, if it has one.
    pub fn row_of(&self, clip: usize, frame: usize) -> Option<usize> {
        let r = self.row_starts[clip] + frame;
        (r < self.row_starts[clip + 1]).then_some(r)
    }

    /// Raw values normalised in place.
    pub fn normalise(&self, x: &mut [f32; FEATURES]) {
        for d in 0..FEATURES {
            x[d] = (x[d] - self.mean[d]) / self.scale[d];
        }
    }
}

/// Each value's mean, and its group's spread over its weight.
fn normalisation(raw: &[f32], weights: &[f32; 5]) -> ([f32; FEATURES], [f32; FEATURES]) {
    let n = (raw.len() / FEATURES).max(1) as f64;
    let mut mean = [0f64; FEATURES];
    for row in raw.chunks_exact(FEATURES) {
        for d in 0..FEATURES {
            mean[d] += row[d] as f64;
        }
    }
    mean.iter_mut().for_each(|m| *m /= n);
    let mut var = [0f64; FEATURES];
    for row in raw.chunks_exact(FEATURES) {
        for d in 0..FEATURES {
            var[d] += (row[d] as f64 - mean[d]).powi(2);
        }
    }
    let mut scale = [1f32; FEATURES];
    for (g, &(_, first, count)) in GROUPS.iter().enumerate() {
        let spread = (first..first + count)
            .map(|d| (var[d] / n).sqrt())
            .sum::<f64>()
            / count as f64;
        // A group that never varies (one clip of one pose) must not divide by zero.
        let s = (spread.max(1e-6) / weights[g].max(1e-6) as f64) as f32;
        scale[first..first + count].fill(s);
    }
    (mean.map(|m| m as f32), scale)
}
