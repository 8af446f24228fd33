//! A clip: a skeleton, a frame time, and per-frame local rotations and translations of
//! every joint, stored frame-major (`rotations[f * joints + j]`).
//!
//! A clip read from BVH also keeps the channel values as the file gave them, so that an
//! unedited clip writes back number for number; any edit drops them, and writing then
//! converts the quaternions back to each joint's Euler order, continuous from frame to
//! frame.

use crate::channels::Channel;
use crate::math::sincos::half_sin_cos_deg_slice;
use crate::math::transpose::transpose;
use crate::math::{quat_to_euler_near, Axis, SlerpWeights};
use crate::parallel::for_each_with;
use crate::pose::{forward_kinematics, Pose, PoseRef};
use crate::skeleton::Skeleton;
use crate::world_positions::{rigid_positions, Lanes};
use glam::{Mat4, Quat, Vec3};
use std::borrow::Cow;
use std::mem::MaybeUninit;

/// Frames times joints that resampling may produce: a frame rate typed wrong (1e9 fps)
/// is an error rather than an allocation that cannot succeed.
pub const MAX_SAMPLES: usize = 500_000_000;

/// How BVH position channels combine with a joint's OFFSET.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum PositionMode {
    /// The channels replace the OFFSET components they name (Blender, MotionBuilder,
    /// bvhio). The default: what captures with a non-zero root OFFSET need.
    #[default]
    Replace,
    /// OFFSET plus channel (three.js, fairmotion).
    Add,
}

/// What sampling does with a time outside the clip.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Wrap {
    /// Before the start, the first frame; after the end, the last.
    #[default]
    Clamp,
    /// Time wraps modulo the duration `(frames - 1) * frame_time`, so the last frame is
    /// followed by the second (the last frame of a cycle usually repeats the first).
    Loop,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ClipError {
    #[error("the frame time must be a positive finite number of seconds, found {0}")]
    FrameTime(f64),
    #[error("{what} has {found} values, expected {expected} ({frames} frames of {per_frame})")]
    Length {
        what: &'static str,
        expected: usize,
        found: usize,
        frames: usize,
        per_frame: usize,
    },
    #[error("the clip has no frames to sample")]
    NoFrames,
    #[error("the sampling time must be finite, found {0}")]
    Time(f64),
    #[error("time {time} s is outside the clip (0 to {duration} s)")]
    OutOfRange { time: f64, duration: f64 },
    #[error("the pose buffer has {found} joints, the clip's skeleton has {expected}")]
    PoseSize { expected: usize, found: usize },
    #[error("the frame rate must be a positive finite number, found {0}")]
    Fps(f64),
    #[error("the interval {start} s to {end} s holds no frame of the clip (0 to {duration} s)")]
    Interval { start: f64, end: f64, duration: f64 },
    #[error("{frames} frames of {joints} joints is more than a clip may hold ({MAX_SAMPLES} joint poses)")]
    TooLarge { frames: usize, joints: usize },
    #[error("frames {start}..{end} are not within the clip's {frames} frames")]
    Frames {
        start: usize,
        end: usize,
        frames: usize,
    },
    #[error("the channel values hold {0}, which is not a finite number")]
    NotFinite(f32),
}

/// The first value that is NaN or infinite. Blocks are checked without an early exit,
/// which the compiler vectorises; only a failing block is searched.
fn first_non_finite(values: &[f32]) -> Option<f32> {
    values
        .chunks(256)
        .find(|b| !b.iter().fold(true, |ok, v| ok & v.is_finite()))
        .and_then(|b| b.iter().find(|v| !v.is_finite()).copied())
}

/// Channel values converted per batch: a batch's columns, sines and cosines stay in
/// the second-level cache, and its loops run over 64 rows or so.
const BATCH_VALUES: usize = 6144;

/// Clips from this many frames on are converted, and their world positions computed,
/// on all cores (feature `parallel`).
const PARALLEL_FRAMES: usize = 512;

/// Frames a task of world positions.
const POSITION_FRAMES: usize = 128;

/// One worker's batch: the clip's joint plans and channels a row, and scratch: the
/// channel values column by column (`cols[c * n + r]` for channel `c` of row `r`),
/// their half-angle sines and cosines, one joint's rotations, a component an array,
/// and the translations of a row before position channels are added.
struct Batch<'p> {
    plans: &'p [JointPlan],
    per: usize,
    cols: Vec<f32>,
    sin: Vec<f32>,
    cos: Vec<f32>,
    q: Vec<f32>,
    translations: Vec<Vec3>,
}

impl<'p> Batch<'p> {
    /// For batches of up to `rows` rows of `per` channels.
    fn new(plans: &'p [JointPlan], per: usize, rows: usize) -> Batch<'p> {
        Batch {
            plans,
            per,
            cols: vec![0.0; rows * per],
            sin: vec![0.0; rows * per],
            cos: vec![0.0; rows * per],
            q: vec![0.0; 4 * rows],
            translations: plans.iter().map(|p| p.translation).collect(),
        }
    }
}

/// The local transforms of the rows of `values` (`b.per` channels each) into `rot`
/// and `tr` (one per joint plan a row). The rows are turned into columns, so that every loop
/// after runs down the rows over contiguous arrays, eight lanes at a time: the
/// half-angle sines and cosines of every value (position channels too: cheaper than
/// picking the rotations out), then, joint by joint, the product of its axis
/// rotations, `q ← q R_axis` one axis a loop with the components in four arrays.
fn convert_rows(
    b: &mut Batch,
    values: &[f32],
    rot: &mut [MaybeUninit<Quat>],
    tr: &mut [MaybeUninit<Vec3>],
) {
    #[cfg(target_arch = "x86_64")]
    if crate::cpu::has_avx2() {
        // SAFETY: the processor has the AVX2 generation (checked above).
        return unsafe { convert_rows_avx2(b, values, rot, tr) };
    }
    convert_rows_in(b, values, rot, tr)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn convert_rows_avx2(
    b: &mut Batch,
    values: &[f32],
    rot: &mut [MaybeUninit<Quat>],
    tr: &mut [MaybeUninit<Vec3>],
) {
    convert_rows_in(b, values, rot, tr)
}

#[inline(always)]
fn convert_rows_in(
    b: &mut Batch,
    values: &[f32],
    rot: &mut [MaybeUninit<Quat>],
    tr: &mut [MaybeUninit<Vec3>],
) {
    let (plans, per) = (b.plans, b.per);
    let j = plans.len();
    let n = values.len() / per;
    // Every entry of `rot` and `tr` is written below (the caller relies on it).
    assert!(rot.len() == n * j && tr.len() == n * j && values.len() == n * per);
    // Every row's translations start as the template; the position channels add on.
    for row in tr.chunks_exact_mut(j) {
        for (t, &v) in row.iter_mut().zip(&b.translations) {
            t.write(v);
        }
    }
    let cols = &mut b.cols[..n * per];
    transpose(values, n, per, cols);
    let (sin, cos) = (&mut b.sin[..n * per], &mut b.cos[..n * per]);
    half_sin_cos_deg_slice(cols, sin, cos);
    let (qx, q) = b.q.split_at_mut(n);
    let (qy, q) = q.split_at_mut(n);
    let (qz, q) = q.split_at_mut(n);
    let qw = &mut q[..n];
    for (ji, p) in plans.iter().enumerate() {
        let col = |slot: u8| (p.start + slot as usize) * n..(p.start + slot as usize + 1) * n;
        for &(slot, axis) in &p.positions[..p.n_positions] {
            let values = &cols[(p.start + slot as usize) * n..][..n];
            for (t, &v) in tr[ji..].iter_mut().step_by(j).zip(values) {
                // Written above from the template: initialised.
                unsafe { t.assume_init_mut()[axis as usize] += v };
            }
        }
        let rest = p.rest_rotation;
        qx.fill(rest.x);
        qy.fill(rest.y);
        qz.fill(rest.z);
        qw.fill(rest.w);
        for &(slot, axis) in &p.rotations[..p.n_rotations] {
            let (s, c) = (&sin[col(slot)], &cos[col(slot)]);
            // q R_axis for R = (s e_axis, c): mul_axis's products, in its order.
            let rows = qx
                .iter_mut()
                .zip(qy.iter_mut())
                .zip(qz.iter_mut())
                .zip(qw.iter_mut());
            let rows = rows.zip(s.iter().zip(c));
            match axis {
                Axis::X => {
                    for ((((x, y), z), w), (&s, &c)) in rows {
                        (*x, *y, *z, *w) = (
                            *x * c + *w * s,
                            *y * c + *z * s,
                            *z * c - *y * s,
                            *w * c - *x * s,
                        );
                    }
                }
                Axis::Y => {
                    for ((((x, y), z), w), (&s, &c)) in rows {
                        (*x, *y, *z, *w) = (
                            *x * c - *z * s,
                            *y * c + *w * s,
                            *z * c + *x * s,
                            *w * c - *y * s,
                        );
                    }
                }
                Axis::Z => {
                    for ((((x, y), z), w), (&s, &c)) in rows {
                        (*x, *y, *z, *w) = (
                            *x * c + *y * s,
                            *y * c - *x * s,
                            *z * c + *w * s,
                            *w * c - *z * s,
                        );
                    }
                }
            }
        }
        for r in 0..n {
            rot[r * j + ji].write(Quat::from_xyzw(qx[r], qy[r], qz[r], qw[r]));
        }
    }
}

/// How one joint's channels become its local transform, worked out once per clip.
struct JointPlan {
    /// Where the joint's channels start in a frame row.
    start: usize,
    /// The translation before position channels are added: the OFFSET with the
    /// components the channels name set to 0 (replace) or kept (add).
    translation: Vec3,
    positions: [(u8, u8); 3],
    n_positions: usize,
    rotations: [(u8, Axis); 3],
    n_rotations: usize,
    rest_rotation: Quat,
}

impl JointPlan {
    fn new(sk: &Skeleton, joint: usize, start: usize, mode: PositionMode) -> JointPlan {
        let mut p = JointPlan {
            start,
            translation: sk.offset(joint),
            positions: [(0, 0); 3],
            n_positions: 0,
            rotations: [(0, Axis::X); 3],
            n_rotations: 0,
            rest_rotation: sk.rest()[joint].rotation,
        };
        for (slot, c) in sk.channels(joint).channels().enumerate() {
            match c {
                Channel::Position(a) => {
                    if mode == PositionMode::Replace {
                        p.translation[a.index()] = 0.0;
                    }
                    p.positions[p.n_positions] = (slot as u8, a.index() as u8);
                    p.n_positions += 1;
                }
                Channel::Rotation(a) => {
                    p.rotations[p.n_rotations] = (slot as u8, a);
                    p.n_rotations += 1;
                }
            }
        }
        p
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Clip {
    skeleton: Skeleton,
    frame_time: f64,
    frames: usize,
    rotations: Vec<Quat>,
    translations: Vec<Vec3>,
    /// Per-frame local scales (glTF), frame-major; empty when every scale is 1.
    scales: Vec<Vec3>,
    positions: PositionMode,
    /// Channel values as read, in degrees and file units, frame-major; `None` once the
    /// clip has been edited.
    source: Option<Vec<f32>>,
}

fn check_frame_time(dt: f64) -> Result<(), ClipError> {
    if dt.is_finite() && dt > 0.0 {
        Ok(())
    } else {
        Err(ClipError::FrameTime(dt))
    }
}

/// `found` values must be `frames * per_frame`.
fn check_length(
    what: &'static str,
    frames: usize,
    per_frame: usize,
    found: usize,
) -> Result<(), ClipError> {
    if found == frames * per_frame {
        Ok(())
    } else {
        Err(ClipError::Length {
            what,
            expected: frames * per_frame,
            found,
            frames,
            per_frame,
        })
    }
}

impl Clip {
    /// A clip from per-frame local rotations and translations of every joint.
    pub fn new(
        skeleton: Skeleton,
        frame_time: f64,
        rotations: Vec<Quat>,
        translations: Vec<Vec3>,
    ) -> Result<Clip, ClipError> {
        check_frame_time(frame_time)?;
        let j = skeleton.len();
        let frames = rotations.len().checked_div(j).unwrap_or(0);
        check_length("rotations", frames, j, rotations.len())?;
        check_length("translations", frames, j, translations.len())?;
        Ok(Clip {
            skeleton,
            frame_time,
            frames,
            rotations,
            translations,
            scales: Vec::new(),
            positions: PositionMode::Replace,
            source: None,
        })
    }

    /// The same clip with per-frame local scales (`frames * joints`, frame-major).
    pub fn with_scales(mut self, scales: Vec<Vec3>) -> Result<Clip, ClipError> {
        check_length("scales", self.frames, self.skeleton.len(), scales.len())?;
        self.scales = scales;
        Ok(self)
    }

    /// Per-frame local scales, frame-major; empty when the clip has none (all 1).
    pub fn scales(&self) -> &[Vec3] {
        &self.scales
    }

    /// A clip from BVH channel values: `values[f * C + c]` for frame `f` and channel `c`
    /// of `C = skeleton.channel_count()`, joints in order and each joint's channels in
    /// its layout's order; angles in degrees. The values are kept for writing back.
    pub fn from_channels(
        skeleton: Skeleton,
        frame_time: f64,
        values: Vec<f32>,
        positions: PositionMode,
    ) -> Result<Clip, ClipError> {
        check_frame_time(frame_time)?;
        let per_frame = skeleton.channel_count();
        let j = skeleton.len();
        let frames = values.len().checked_div(per_frame).unwrap_or(0);
        check_length("channel values", frames, per_frame, values.len())?;
        if let Some(bad) = first_non_finite(&values) {
            return Err(ClipError::NotFinite(bad));
        }
        let mut start = 0;
        let plans: Vec<JointPlan> = (0..j)
            .map(|i| {
                let p = JointPlan::new(&skeleton, i, start, positions);
                start += skeleton.channels(i).len();
                p
            })
            .collect();
        // Left uninitialised until the workers fill them (every entry, in parallel):
        // no pass to zero them first.
        let mut rotations: Vec<Quat> = Vec::with_capacity(frames * j);
        let mut translations: Vec<Vec3> = Vec::with_capacity(frames * j);
        let per = per_frame.max(1);
        let batch_rows = (BATCH_VALUES / per).max(8).min(frames).max(1);
        let batches = values[..frames * per_frame].chunks(batch_rows * per);
        let out = rotations.spare_capacity_mut()[..frames * j]
            .chunks_mut(batch_rows * j)
            .zip(translations.spare_capacity_mut()[..frames * j].chunks_mut(batch_rows * j));
        for_each_with(
            batches.zip(out),
            frames >= PARALLEL_FRAMES,
            || Batch::new(&plans, per, batch_rows),
            |b, (rows, (rot, tr))| convert_rows(b, rows, rot, tr),
        );
        // SAFETY: convert_rows wrote every rotation and translation of every row.
        unsafe {
            rotations.set_len(frames * j);
            translations.set_len(frames * j);
        }
        Ok(Clip {
            skeleton,
            frame_time,
            frames,
            rotations,
            translations,
            scales: Vec::new(),
            positions,
            source: Some(values),
        })
    }

    pub fn skeleton(&self) -> &Skeleton {
        &self.skeleton
    }

    /// Seconds between frames.
    pub fn frame_time(&self) -> f64 {
        self.frame_time
    }

    pub fn fps(&self) -> f64 {
        1.0 / self.frame_time
    }

    pub fn num_frames(&self) -> usize {
        self.frames
    }

    pub fn num_joints(&self) -> usize {
        self.skeleton.len()
    }

    /// Time of the last frame: `(frames - 1) * frame_time`, 0 for fewer than two frames.
    pub fn duration(&self) -> f64 {
        self.frames.saturating_sub(1) as f64 * self.frame_time
    }

    pub fn position_mode(&self) -> PositionMode {
        self.positions
    }

    /// All local rotations, frame-major.
    pub fn rotations(&self) -> &[Quat] {
        &self.rotations
    }

    /// All local translations, frame-major.
    pub fn translations(&self) -> &[Vec3] {
        &self.translations
    }

    /// Mutable rotations: the clip counts as edited from here on.
    pub fn rotations_mut(&mut self) -> &mut [Quat] {
        self.source = None;
        &mut self.rotations
    }

    /// Mutable translations: the clip counts as edited from here on.
    pub fn translations_mut(&mut self) -> &mut [Vec3] {
        self.source = None;
        &mut self.translations
    }

    /// Whether the channel values read from the file are still those of the clip.
    pub fn has_source_channels(&self) -> bool {
        self.source.is_some()
    }

    /// Frame `i` exactly, borrowed. Panics if `i >= num_frames()` (an index from the
    /// caller, not from a file).
    pub fn frame(&self, i: usize) -> PoseRef<'_> {
        let j = self.skeleton.len();
        PoseRef {
            rotations: &self.rotations[i * j..(i + 1) * j],
            translations: &self.translations[i * j..(i + 1) * j],
            scales: if self.scales.is_empty() {
                &[]
            } else {
                &self.scales[i * j..(i + 1) * j]
            },
        }
    }

    /// Whether `t` names a time of the clip, 0 to [`Clip::duration`] (a nanosecond
    /// past the end still counts: durations are sums of rounded frame times). What the
    /// command line, the viewer and Python check before sampling a time a person typed;
    /// [`Clip::sample`] itself clamps, as runtimes want.
    pub fn check_time(&self, t: f64) -> Result<(), ClipError> {
        if !t.is_finite() {
            return Err(ClipError::Time(t));
        }
        if self.frames == 0 {
            return Err(ClipError::NoFrames);
        }
        if !(0.0..=self.duration() + 1e-9).contains(&t) {
            return Err(ClipError::OutOfRange {
                time: t,
                duration: self.duration(),
            });
        }
        Ok(())
    }

    /// Fractional frame index for time `t` (seconds), after wrapping.
    fn frame_position(&self, t: f64, wrap: Wrap) -> Result<f64, ClipError> {
        if !t.is_finite() {
            return Err(ClipError::Time(t));
        }
        if self.frames == 0 {
            return Err(ClipError::NoFrames);
        }
        let last = (self.frames - 1) as f64;
        let mut u = t / self.frame_time;
        if wrap == Wrap::Loop && last > 0.0 {
            u = u.rem_euclid(last);
        }
        u = u.clamp(0.0, last);
        // A time that names a frame up to rounding gives that frame exactly.
        let r = u.round();
        if (u - r).abs() < 1e-6 {
            u = r;
        }
        Ok(u)
    }

    /// The pose at time `t`: slerp between the two frames around `t` for rotations,
    /// linear for translations. `out` must have one entry per joint (see
    /// [`Pose::identity`]); nothing is allocated.
    pub fn sample(&self, t: f64, wrap: Wrap, out: &mut Pose) -> Result<(), ClipError> {
        let j = self.skeleton.len();
        if out.rotations.len() != j || out.translations.len() != j {
            return Err(ClipError::PoseSize {
                expected: j,
                found: out.rotations.len().min(out.translations.len()),
            });
        }
        let u = self.frame_position(t, wrap)?;
        let i0 = u.floor() as usize;
        let i1 = (i0 + 1).min(self.frames - 1);
        let alpha = (u - i0 as f64) as f32;
        let (r0, r1) = (
            &self.rotations[i0 * j..][..j],
            &self.rotations[i1 * j..][..j],
        );
        let (t0, t1) = (
            &self.translations[i0 * j..][..j],
            &self.translations[i1 * j..][..j],
        );
        let w = SlerpWeights::new(alpha);
        for k in 0..j {
            out.rotations[k] = w.apply(r0[k], r1[k]);
            out.translations[k] = t0[k].lerp(t1[k], alpha);
        }
        if self.scales.is_empty() {
            out.scales.clear();
        } else {
            // Only clips with scales (glTF) reach this; resizing allocates once.
            out.scales.resize(j, Vec3::ONE);
            let (s0, s1) = (&self.scales[i0 * j..][..j], &self.scales[i1 * j..][..j]);
            for k in 0..j {
                out.scales[k] = s0[k].lerp(s1[k], alpha);
            }
        }
        Ok(())
    }

    fn check_output(
        &self,
        what: &'static str,
        frames: usize,
        found: usize,
    ) -> Result<(), ClipError> {
        check_length(what, frames, self.skeleton.len(), found)
    }

    /// Model-space matrices of every joint at frames `frames` into `out`
    /// (`frames.len() * joints`, frame-major).
    pub fn world_matrices(
        &self,
        frames: std::ops::Range<usize>,
        out: &mut [Mat4],
    ) -> Result<(), ClipError> {
        self.check_range(&frames)?;
        self.check_output("matrix output", frames.len(), out.len())?;
        let j = self.skeleton.len();
        for (f, model) in frames.zip(out.chunks_exact_mut(j.max(1))) {
            forward_kinematics(&self.skeleton, self.frame(f), model)
                .expect("frame sizes match the skeleton");
        }
        Ok(())
    }

    /// Model-space positions of every joint at frames `frames` into `out`
    /// (`frames.len() * joints`, frame-major).
    pub fn world_positions(
        &self,
        frames: std::ops::Range<usize>,
        out: &mut [Vec3],
    ) -> Result<(), ClipError> {
        // SAFETY: a Vec3 is a valid MaybeUninit<Vec3>, and only Vec3s are written.
        let out = unsafe { &mut *(out as *mut [Vec3] as *mut [MaybeUninit<Vec3>]) };
        self.world_positions_uninit(frames, out).map(|_| ())
    }

    /// [`Clip::world_positions`] into a buffer that need not be initialised (no pass
    /// to zero it first): every entry is written, and returned as initialised.
    pub fn world_positions_uninit<'o>(
        &self,
        frames: std::ops::Range<usize>,
        out: &'o mut [MaybeUninit<Vec3>],
    ) -> Result<&'o mut [Vec3], ClipError> {
        self.check_range(&frames)?;
        self.check_output("position output", frames.len(), out.len())?;
        let j = self.skeleton.len();
        if self.scales.is_empty() {
            let parents = self.skeleton.parents();
            let chunks = frames
                .clone()
                .step_by(POSITION_FRAMES)
                .zip(out.chunks_mut(POSITION_FRAMES * j.max(1)));
            let (rotations, translations) = (&self.rotations, &self.translations);
            for_each_with(
                chunks,
                frames.len() >= PARALLEL_FRAMES,
                || {
                    (
                        vec![Lanes::<8>::default(); j],
                        vec![Lanes::<1>::default(); j],
                    )
                },
                |(world8, world1), (start, out)| {
                    // Eight frames side by side, then the rest one at a time.
                    let (mut f, end) = (start, start + out.len() / j.max(1));
                    let mut rest = out;
                    while f < end {
                        let lanes = if f + 8 <= end { 8 } else { 1 };
                        let (o, r) = rest.split_at_mut(lanes * j);
                        let (q, t) = (&rotations[f * j..], &translations[f * j..]);
                        match lanes {
                            8 => rigid_positions::<8>(parents, q, t, world8, o),
                            _ => rigid_positions::<1>(parents, q, t, world1, o),
                        }
                        (f, rest) = (f + lanes, r);
                    }
                },
            );
        } else {
            let mut model = vec![Mat4::IDENTITY; j];
            for (f, o) in frames.zip(out.chunks_exact_mut(j.max(1))) {
                forward_kinematics(&self.skeleton, self.frame(f), &mut model)
                    .expect("frame sizes match the skeleton");
                for (p, m) in o.iter_mut().zip(&model) {
                    p.write(m.w_axis.truncate());
                }
            }
        }
        // SAFETY: both ways wrote every entry (rigid_positions every joint of every
        // pose; the loop above every joint of every frame).
        Ok(unsafe { &mut *(out as *mut [MaybeUninit<Vec3>] as *mut [Vec3]) })
    }

    fn check_range(&self, frames: &std::ops::Range<usize>) -> Result<(), ClipError> {
        if frames.start <= frames.end && frames.end <= self.frames {
            Ok(())
        } else {
            Err(ClipError::Frames {
                start: frames.start,
                end: frames.end,
                frames: self.frames,
            })
        }
    }

    /// Model-space positions of every joint at each of `times` (sampled, then forward
    /// kinematics) into `out` (`times.len() * joints`).
    pub fn world_positions_at(
        &self,
        times: &[f64],
        wrap: Wrap,
        out: &mut [Vec3],
    ) -> Result<(), ClipError> {
        self.check_output("position output", times.len(), out.len())?;
        let j = self.skeleton.len();
        let mut pose = Pose::identity(j);
        // Quaternions for rigid clips, matrices for scaled ones: only one is used.
        let rigid = self.scales.is_empty();
        let mut model = vec![Mat4::IDENTITY; if rigid { 0 } else { j }];
        let mut world = vec![Lanes::<1>::default(); if rigid { j } else { 0 }];
        for (&t, o) in times.iter().zip(out.chunks_exact_mut(j.max(1))) {
            self.sample(t, wrap, &mut pose)?;
            if rigid {
                // The same forward kinematics as world_positions.
                let parents = self.skeleton.parents();
                // SAFETY: a Vec3 is a valid MaybeUninit<Vec3>, and only Vec3s are written.
                let o = unsafe { &mut *(o as *mut [Vec3] as *mut [MaybeUninit<Vec3>]) };
                rigid_positions::<1>(parents, &pose.rotations, &pose.translations, &mut world, o);
                continue;
            }
            forward_kinematics(&self.skeleton, pose.as_ref(), &mut model)
                .expect("pose sizes match the skeleton");
            for (p, m) in o.iter_mut().zip(&model) {
                *p = m.w_axis.truncate();
            }
        }
        Ok(())
    }

    /// Smallest box holding every joint at every frame, `(min, max)`; `None` without
    /// frames.
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        if self.frames == 0 || self.skeleton.is_empty() {
            return None;
        }
        let mut p = vec![Vec3::ZERO; self.frames * self.skeleton.len()];
        self.world_positions(0..self.frames, &mut p).ok()?;
        let min = p.iter().fold(Vec3::splat(f32::INFINITY), |a, &b| a.min(b));
        let max = p
            .iter()
            .fold(Vec3::splat(f32::NEG_INFINITY), |a, &b| a.max(b));
        Some((min, max))
    }

    /// A new clip of the same motion at exactly `fps` frames per second, sampled by
    /// slerp from time 0. The last key's pose is part of the clip: when the duration
    /// is not a whole number of new frames, one more frame past it holds the last pose
    /// (clamped), so 3.417 s at 30 fps gives 104 frames, 3.433 s.
    pub fn resample(&self, fps: f64) -> Result<Clip, ClipError> {
        if !(fps.is_finite() && fps > 0.0) {
            return Err(ClipError::Fps(fps));
        }
        let step = 1.0 / fps;
        self.sample_frames(0.0, step, self.frames_to_cover(self.duration(), step))
    }

    /// A new clip of the same motion and duration at `fps` frames per second or a
    /// little more: the frame time divides the duration, so that the first and last
    /// frames are the clip's own (what playback that loops needs).
    pub fn resample_fitted(&self, fps: f64) -> Result<Clip, ClipError> {
        if !(fps.is_finite() && fps > 0.0) {
            return Err(ClipError::Fps(fps));
        }
        let d = self.duration();
        let count = self.frames_to_cover(d, 1.0 / fps);
        let step = if count > 1 {
            d / (count - 1) as f64
        } else {
            1.0 / fps
        };
        self.sample_frames(0.0, step, count)
    }

    /// Frames every `step` seconds from 0 until one is at or past `span` (a frame
    /// short of it by a thousandth of a step counts: frame times read from files are
    /// rounded, 0.0083333 for 1/120 s).
    fn frames_to_cover(&self, span: f64, step: f64) -> usize {
        ((span / step - 1e-3).ceil().max(0.0) as usize).saturating_add(1)
    }

    /// The clip trimmed to `start..end` seconds (each bound optional) and then, with
    /// `fps`, resampled: what `osteon convert --start --end --fps` does.
    pub fn retimed(
        &self,
        start: Option<f64>,
        end: Option<f64>,
        fps: Option<f64>,
    ) -> Result<Clip, ClipError> {
        let mut clip = match (start, end) {
            (None, None) => self.clone(),
            _ => self.trim(start.unwrap_or(0.0), end.unwrap_or(self.duration()))?,
        };
        if let Some(f) = fps {
            clip = clip.resample(f)?;
        }
        Ok(clip)
    }

    /// The part of the clip from `start` to `end` seconds (clamped to the clip), at the
    /// same frame rate. When `start` and `end` fall on frames, the frames are kept as
    /// they are (channel values included); otherwise they are sampled.
    pub fn trim(&self, start: f64, end: f64) -> Result<Clip, ClipError> {
        let duration = self.duration();
        let (s, e) = (start.max(0.0), end.min(duration));
        if !(s.is_finite() && e.is_finite()) || s > e + 1e-9 || self.frames == 0 {
            return Err(ClipError::Interval {
                start,
                end,
                duration,
            });
        }
        let (a, b) = (s / self.frame_time, e / self.frame_time);
        let on_frame = |u: f64| (u - u.round()).abs() < 1e-6;
        if !(on_frame(a) && on_frame(b)) {
            return self.sample_range(s, e, self.frame_time);
        }
        let (a, b) = (
            a.round() as usize,
            (b.round() as usize).min(self.frames - 1),
        );
        let j = self.skeleton.len();
        let per = self.skeleton.channel_count();
        Ok(Clip {
            skeleton: self.skeleton.clone(),
            frame_time: self.frame_time,
            frames: b + 1 - a,
            rotations: self.rotations[a * j..(b + 1) * j].to_vec(),
            translations: self.translations[a * j..(b + 1) * j].to_vec(),
            scales: if self.scales.is_empty() {
                Vec::new()
            } else {
                self.scales[a * j..(b + 1) * j].to_vec()
            },
            positions: self.positions,
            source: self
                .source
                .as_ref()
                .map(|v| v[a * per..(b + 1) * per].to_vec()),
        })
    }

    /// Frames sampled every `step` seconds from `start` while not past `end`.
    fn sample_range(&self, start: f64, end: f64, step: f64) -> Result<Clip, ClipError> {
        // A frame time read from a file is rounded (0.0083333 for 1/120 s): a last frame
        // short of `end` by a thousandth of a step still counts.
        let count = ((end - start) / step + 1e-3).floor() as usize + 1;
        self.sample_frames(start, step, count)
    }

    /// `count` frames sampled every `step` seconds from `start` (clamped to the clip).
    fn sample_frames(&self, start: f64, step: f64, count: usize) -> Result<Clip, ClipError> {
        if self.frames == 0 {
            return Err(ClipError::NoFrames);
        }
        let j = self.skeleton.len();
        if count.saturating_mul(j.max(1)) > MAX_SAMPLES {
            return Err(ClipError::TooLarge {
                frames: count,
                joints: j,
            });
        }
        let mut rotations = Vec::with_capacity(count * j);
        let mut translations = Vec::with_capacity(count * j);
        let mut scales = Vec::new();
        let mut pose = Pose::identity(j);
        for k in 0..count {
            self.sample(start + k as f64 * step, Wrap::Clamp, &mut pose)?;
            rotations.extend_from_slice(&pose.rotations);
            translations.extend_from_slice(&pose.translations);
            scales.extend_from_slice(&pose.scales);
        }
        let mut clip = Clip::new(self.skeleton.clone(), step, rotations, translations)?;
        clip.scales = scales;
        clip.positions = self.positions;
        Ok(clip)
    }

    /// The clip with `rotations` (one per joint) set as a key at `frame`, blended into
    /// the `span` frames on each side: frame `frame ± d` gets `slerp(q, key, w)` with
    /// `w = 1 - smoothstep(d / (span + 1))`, so the key holds at its frame and fades
    /// out towards its neighbours (what posing a frame of a clip by hand wants).
    pub fn with_key(
        &self,
        frame: usize,
        rotations: &[Quat],
        span: usize,
    ) -> Result<Clip, ClipError> {
        let j = self.skeleton.len();
        if frame >= self.frames {
            return Err(ClipError::Frames {
                start: frame,
                end: frame + 1,
                frames: self.frames,
            });
        }
        check_length("key rotations", 1, j, rotations.len())?;
        let mut out = self.clone();
        let r = out.rotations_mut();
        for f in frame.saturating_sub(span)..(frame + span + 1).min(self.frames) {
            let w = 1.0 - crate::math::smoothstep(f.abs_diff(frame) as f32 / (span + 1) as f32);
            for k in 0..j {
                r[f * j + k] = crate::math::slerp(r[f * j + k], rotations[k].normalize(), w);
            }
        }
        Ok(out)
    }

    /// Moves the roots by `delta` at every frame. Channel values read from BVH follow:
    /// for each root and axis, the position channel moves when it carries the position
    /// (the replace reading), the OFFSET moves otherwise, so the clip still writes back
    /// as the motion it is.
    pub fn move_roots(&mut self, delta: Vec3) {
        let j = self.skeleton.len();
        let roots: Vec<usize> = self.skeleton.roots().collect();
        for &r in &roots {
            for f in 0..self.frames {
                self.translations[f * j + r] += delta;
            }
        }
        let per = self.skeleton.channel_count();
        let mut offset_shift = vec![Vec3::ZERO; j];
        let mut start = 0;
        for i in 0..j {
            let layout = *self.skeleton.channels(i);
            if self.skeleton.parent(i).is_none() {
                let mut by_offset = delta;
                for (slot, c) in layout.channels().enumerate() {
                    if let (Channel::Position(a), PositionMode::Replace) = (c, self.positions) {
                        by_offset[a.index()] = 0.0;
                        if let Some(values) = &mut self.source {
                            for row in values.chunks_exact_mut(per.max(1)) {
                                row[start + slot] += delta[a.index()];
                            }
                        }
                    }
                }
                offset_shift[i] = by_offset;
            }
            start += layout.len();
        }
        let mut defs = Vec::with_capacity(j);
        for i in 0..j {
            let mut rest = self.skeleton.rest()[i];
            rest.translation += offset_shift[i];
            defs.push(crate::skeleton::JointDef {
                name: self.skeleton.name(i).to_string(),
                parent: self.skeleton.parent(i),
                rest,
                channels: *self.skeleton.channels(i),
                end_site: self.skeleton.is_end_site(i),
            });
        }
        self.skeleton = Skeleton::new(defs).expect("the same tree");
    }

    /// The clip in other units: every offset and translation times `s`.
    pub fn scaled(&self, s: f32) -> Clip {
        let mut source = self.source.clone();
        if let Some(values) = &mut source {
            let per = self.skeleton.channel_count();
            let mut is_pos = Vec::with_capacity(per);
            for i in 0..self.skeleton.len() {
                is_pos.extend(
                    self.skeleton
                        .channels(i)
                        .channels()
                        .map(|c| matches!(c, Channel::Position(_))),
                );
            }
            for row in values.chunks_exact_mut(per.max(1)) {
                for (v, &p) in row.iter_mut().zip(&is_pos) {
                    if p {
                        *v *= s;
                    }
                }
            }
        }
        Clip {
            skeleton: self.skeleton.scaled(s),
            frame_time: self.frame_time,
            frames: self.frames,
            rotations: self.rotations.clone(),
            translations: self.translations.iter().map(|&t| t * s).collect(),
            scales: self.scales.clone(),
            positions: self.positions,
            source,
        }
    }

    /// The channel values of every frame, as a BVH MOTION section lists them (BVH has
    /// no scale channels: scales are not part of them): those
    /// read from the file while the clip is unedited, otherwise computed from the
    /// rotations (Euler angles in each joint's order, in degrees, continuous from frame
    /// to frame) and translations.
    pub fn channel_values(&self) -> Cow<'_, [f32]> {
        if let Some(v) = &self.source {
            return Cow::Borrowed(v);
        }
        let sk = &self.skeleton;
        let j = sk.len();
        let per = sk.channel_count();
        let mut out = Vec::with_capacity(self.frames * per);
        let mut prev = vec![[0.0f32; 3]; j];
        for f in 0..self.frames {
            for i in 0..j {
                let layout = sk.channels(i);
                if layout.is_empty() {
                    continue;
                }
                let (axes, n) = layout.rotation_axes_array();
                let q = sk.rest()[i].rotation.inverse() * self.rotations[f * j + i];
                let e = quat_to_euler_near(&axes[..n], q, prev[i]);
                prev[i] = e;
                let t = self.translations[f * j + i];
                let offset = sk.offset(i);
                let mut r = 0;
                for ch in layout.channels() {
                    out.push(match ch {
                        Channel::Position(a) => match self.positions {
                            PositionMode::Replace => t[a.index()],
                            PositionMode::Add => t[a.index()] - offset[a.index()],
                        },
                        Channel::Rotation(_) => {
                            r += 1;
                            e[r - 1].to_degrees()
                        }
                    });
                }
            }
        }
        Cow::Owned(out)
    }
}
