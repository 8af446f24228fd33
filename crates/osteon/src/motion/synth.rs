//! New motion from a motion graph (Kovar et al. 2002, §4): a random walk. At each
//! frame the walk either goes on in its clip or takes one of the transitions that
//! leave that frame (going on at least as likely as all of them together); a
//! transition plays its window blended,
//!
//! `q_m = slerp(a_m, G b_m, α_m)`, `p_m = lerp(a_m, G b_m, α_m)`,
//! `α_m = smoothstep((m + 1) / (k + 1))`, `m = 0 .. k`,
//!
//! `a` the frames leaving, `b` the frames arriving laid on them by the transition's
//! floor alignment `G` (roots only: every other joint is local), and the walk goes on
//! in the arriving clip, every later frame carried by `G` too. So the root's path is
//! continuous and every frame outside a blend is a frame of a source clip, turned and
//! shifted in the floor.

use super::align::FloorAlign;
use super::graph::MotionGraph;
use super::MotionError;
use crate::clip::Clip;
use crate::math::{slerp, smoothstep};
use glam::{Quat, Vec3};

/// A stretch of one source clip played as it is: frames `start ..= end`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Segment {
    pub source: usize,
    pub start: usize,
    pub end: usize,
}

/// A transition taken: from `(clip, frame)` (the blend's first leaving frame) to
/// `(clip, frame)` (its last arriving frame), starting at output frame `frame`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct UsedTransition {
    pub from: (usize, usize),
    pub to: (usize, usize),
    pub frame: usize,
}

/// What a walk was made of.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Report {
    pub segments: Vec<Segment>,
    pub transitions: Vec<UsedTransition>,
}

struct Rng(u64);
impl Rng {
    fn below(&mut self, n: usize) -> usize {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        ((self.0 >> 11) % n as u64) as usize
    }
}

/// One output frame under construction.
struct Writer<'a> {
    clips: &'a [Clip],
    roots: Vec<bool>,
    rotations: Vec<Quat>,
    translations: Vec<Vec3>,
}

impl Writer<'_> {
    /// Joint `j` of frame `f` of clip `c`, a root carried by `g`.
    fn joint(&self, c: usize, f: usize, j: usize, g: &FloorAlign) -> (Quat, Vec3) {
        let p = self.clips[c].frame(f);
        let (r, t) = (p.rotations[j], p.translations[j]);
        if self.roots[j] {
            ((g.rotation() * r).normalize(), g.apply(t))
        } else {
            (r, t)
        }
    }

    /// Appends frame `f` of clip `c`, its roots carried by `g`.
    fn push(&mut self, c: usize, f: usize, g: &FloorAlign) {
        for j in 0..self.roots.len() {
            let (r, t) = self.joint(c, f, j, g);
            self.rotations.push(r);
            self.translations.push(t);
        }
    }

    /// Blends the frame last appended towards frame `f` of clip `c` (carried by `g`)
    /// by `a`.
    fn blend_last(&mut self, c: usize, f: usize, g: &FloorAlign, a: f32) {
        let n = self.roots.len();
        let start = self.rotations.len() - n;
        for j in 0..n {
            let (r, t) = self.joint(c, f, j, g);
            self.rotations[start + j] = slerp(self.rotations[start + j], r, a);
            self.translations[start + j] = self.translations[start + j].lerp(t, a);
        }
    }
}

/// The weight of the arriving frame at frame `m` of a blend of `k`:
/// `smoothstep((m + 1) / (k + 1))`.
pub(crate) fn blend_weight(m: usize, k: usize) -> f32 {
    smoothstep((m + 1) as f32 / (k + 1) as f32)
}

/// Each node's leaving transitions (indices into `graph.transitions`).
pub(crate) fn leaving(graph: &MotionGraph) -> Vec<Vec<usize>> {
    let mut out: Vec<Vec<usize>> = vec![Vec::new(); graph.kept.len()];
    for (t, tr) in graph.transitions.iter().enumerate() {
        out[tr.from].push(t);
    }
    out
}

/// A walk under construction: where it is in the graph, how its frames are laid on
/// the floor, what it has written and what it was made of. [`walk`] and
/// [`super::path::follow`] choose; this plays their choices.
pub(crate) struct Walker<'a> {
    pub graph: &'a MotionGraph,
    /// The node (global frame) the walk is about to play.
    pub node: usize,
    /// How the playing clip's frames are laid on the floor.
    pub g: FloorAlign,
    /// Frames written.
    pub out: usize,
    /// Each node's leaving transitions (indices into `graph.transitions`).
    pub leaving: Vec<Vec<usize>>,
    w: Writer<'a>,
    pub report: Report,
}

impl<'a> Walker<'a> {
    pub fn new(
        graph: &'a MotionGraph,
        clips: &'a [Clip],
        node: usize,
        g: FloorAlign,
        capacity: usize,
    ) -> Result<Walker<'a>, MotionError> {
        if clips.len() + 1 != graph.starts.len() {
            return Err(MotionError::Sources {
                expected: graph.starts.len() - 1,
                found: clips.len(),
            });
        }
        let sk = clips[0].skeleton();
        Ok(Walker {
            graph,
            node,
            g,
            out: 0,
            leaving: leaving(graph),
            w: Writer {
                clips,
                roots: (0..sk.len()).map(|j| sk.parent(j).is_none()).collect(),
                rotations: Vec::with_capacity(capacity * sk.len()),
                translations: Vec::with_capacity(capacity * sk.len()),
            },
            report: Report::default(),
        })
    }

    /// Plays the node's frame and goes on to the next in its clip.
    pub fn go_on(&mut self) {
        let (graph, k) = (self.graph, self.graph.window);
        let (c, f) = graph.locate(self.node);
        let report = &mut self.report;
        let out = self.out;
        match report.segments.last_mut() {
            Some(s)
                if s.source == c
                    && s.end + 1 == f
                    && report.transitions.last().is_none_or(|t| t.frame + k < out) =>
            {
                s.end = f
            }
            _ => report.segments.push(super::Segment {
                source: c,
                start: f,
                end: f,
            }),
        }
        self.w.push(c, f, &self.g);
        self.out += 1;
        self.node += 1;
    }

    /// Plays transition `t` (leaving the node): its window blended, and goes on after
    /// it.
    pub fn take(&mut self, t: usize) {
        let graph = self.graph;
        let k = graph.window;
        let tr = &graph.transitions[t];
        let (ca, fa) = graph.locate(tr.from);
        let (cb, fb) = graph.locate(tr.to);
        self.report.transitions.push(UsedTransition {
            from: (ca, fa),
            to: (cb, fb),
            frame: self.out,
        });
        let arriving = self.g.then_after(&tr.align);
        for m in 0..k {
            self.w.push(ca, fa + m, &self.g);
            self.w
                .blend_last(cb, fb + 1 + m - k, &arriving, blend_weight(m, k));
        }
        self.out += k;
        self.g = arriving;
        self.node = tr.to + 1;
    }

    /// The clip of the first `frames` frames written, and the report. With
    /// `plant_feet` the feet are kept planted through the blends by footlock (contacts
    /// found on the whole walk). A blend's two ends are frames of the clips, whose feet
    /// stand in different places: pinning within the blend alone would only move the
    /// slide inside it, so the pins hold from the blend's start to a window after its
    /// end and ease out over the last third; only the legs (hip, knee, foot) of those
    /// frames change. A skeleton without two feet keeps its blends.
    pub fn finish(
        mut self,
        frames: usize,
        plant_feet: bool,
    ) -> Result<(Clip, Report), MotionError> {
        let sk = self.w.clips[0].skeleton();
        let j = sk.len();
        let frames = frames.min(self.out);
        self.w.rotations.truncate(frames * j);
        self.w.translations.truncate(frames * j);
        let clip = Clip::new(
            sk.clone(),
            self.graph.frame_time,
            self.w.rotations,
            self.w.translations,
        )?;
        if !plant_feet || crate::ik::footlock::find_feet(sk).len() != 2 {
            return Ok((clip, self.report));
        }
        let k = self.graph.window;
        let mut strength = vec![0f32; frames];
        for t in &self.report.transitions {
            // Full from the blend's start to `k` frames after its end (a stance that
            // spans the blend stays where the leaving clip put the foot), easing out
            // over the last third.
            for m in 0..2 * k {
                if let Some(s) = strength.get_mut(t.frame + m) {
                    let edge = ((2 * k - 1 - m) as f32 / (k as f32 / 3.0)).min(1.0);
                    *s = s.max(smoothstep(edge));
                }
            }
        }
        let options = crate::ik::footlock::FootlockOptions::default();
        match crate::ik::footlock::footlock_where(&clip, None, &options, Some(&strength)) {
            Ok((planted, _)) => Ok((planted, self.report)),
            Err(_) => Ok((clip, self.report)),
        }
    }
}

/// A random walk of `seconds` through `graph` over `clips` (the clips it was built
/// from, at its frame rate: [`MotionGraph::prepare`]), from a seeded generator: every
/// frame outside a blend is a frame of a source clip.
pub fn walk(
    graph: &MotionGraph,
    clips: &[Clip],
    seconds: f64,
    seed: u64,
) -> Result<(Clip, Report), MotionError> {
    walk_with(graph, clips, seconds, seed, false)
}

/// [`walk`], with `plant_feet` the feet kept planted through the blends (see
/// [`Walker::finish`]: the legs of the window after each blend change too).
pub fn walk_with(
    graph: &MotionGraph,
    clips: &[Clip],
    seconds: f64,
    seed: u64,
    plant_feet: bool,
) -> Result<(Clip, Report), MotionError> {
    let total = ((seconds / graph.frame_time).round() as usize).max(1);
    let n = graph.kept.len();
    let mut rng = Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1);
    let kept: Vec<usize> = (0..n).filter(|&f| graph.kept[f]).collect();
    if kept.is_empty() {
        return Err(MotionError::NoCycle(graph.threshold));
    }
    let start = kept[rng.below(kept.len())];
    let mut walker = Walker::new(graph, clips, start, FloorAlign::IDENTITY, total)?;
    while walker.out < total {
        let node = walker.node;
        let go_on = graph.continues(node);
        let take = walker.leaving[node].len();
        let options = take + usize::from(go_on);
        if options == 0 {
            // Not in the graph's component: the graph was edited or is not this one's.
            return Err(MotionError::NoCycle(graph.threshold));
        }
        // Going on is as likely as all the transitions together: stretches of the
        // clips stay long enough to read as motion.
        let pick = if go_on && take > 0 && rng.below(2) == 0 {
            take
        } else {
            rng.below(options)
        };
        if pick < take {
            walker.take(walker.leaving[node][pick]);
        } else {
            walker.go_on();
        }
    }
    walker.finish(total, plant_feet)
}
