//! A walk through a motion graph that follows a path on the floor (Kovar et al. 2002,
//! §5): branch and bound over the graph's walks a horizon ahead, the first part of
//! the best kept, again and again until the path's end.
//!
//! A walk's cost is summed over its frames `i`, with `r_i` the root on the floor,
//! `P(s)` the point of the path at arc length `s`, and `s_i` how far along the path
//! the walk has come: the arc length of the path's point nearest `r_i`, searched from
//! `s_{i-1}` on (never back, at most two fastest steps ahead):
//!
//! `c = Σ_i |r_i - P(s_i)|² + ρ (v dt - min(s_i - s_{i-1}, v dt))`,
//!
//! the deviation from the path (the paper's, with progress measured along the path
//! rather than along the walk, so that a walk wandering on the spot does not count as
//! going on), plus a charge on each frame's shortfall from the graph's fastest root
//! speed `v` (`ρ` in body sizes): without it standing still at the start would cost
//! nothing. Every term is
//! at least zero, so the cost of a part of a walk is a lower bound on the cost of any
//! walk that begins with it: a search that has found a complete walk of cost `c*`
//! drops every part whose cost reaches `c*` (branch and bound). From a node the
//! choices are each transition leaving it and going on in its clip to the next node
//! with a choice; the choices with the cheapest next step are tried first, so that a
//! good bound comes early. A search looks `horizon` seconds ahead and keeps the
//! choices of its best walk that cover the first `commit` seconds.

use super::align::FloorAlign;
use super::graph::MotionGraph;
use super::synth::{Report, Walker};
use super::MotionError;
use crate::clip::Clip;
use glam::{Vec2, Vec3};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathOptions {
    /// Seconds a search looks ahead.
    pub horizon: f64,
    /// Seconds of each search's best walk that are kept.
    pub commit: f64,
    /// Partial walks a search may extend (it returns the best found when it runs out).
    pub budget: usize,
    /// The longest walk, seconds (a path the graph cannot finish ends there).
    pub max_seconds: f64,
    /// The feet kept planted through the blends ([`super::synth::walk_with`]).
    pub plant_feet: bool,
    /// The charge `ρ` on a frame's shortfall from the fastest speed, in rest sizes
    /// of the skeleton (the rest joints' box diagonal).
    pub progress: f32,
}

impl Default for PathOptions {
    fn default() -> Self {
        PathOptions {
            horizon: 2.0,
            commit: 0.5,
            budget: 20_000,
            max_seconds: 600.0,
            progress: 0.1,
            plant_feet: false,
        }
    }
}

/// A polyline on the floor (x, z), by arc length.
#[derive(Debug, Clone, PartialEq)]
pub struct FloorPath {
    points: Vec<Vec2>,
    /// Arc length at each point.
    at: Vec<f32>,
}

impl FloorPath {
    /// The path through `points` (at least two, finite; repeated points are dropped).
    pub fn new(points: &[Vec2]) -> Result<FloorPath, MotionError> {
        let mut kept: Vec<Vec2> = Vec::with_capacity(points.len());
        for &p in points {
            if !p.is_finite() {
                return Err(MotionError::Path(format!(
                    "a path point is not finite: {p}"
                )));
            }
            if kept.last().is_none_or(|q| q.distance(p) > 1e-6) {
                kept.push(p);
            }
        }
        if kept.len() < 2 {
            return Err(MotionError::Path(
                "a path needs at least two distinct points".into(),
            ));
        }
        let mut at = vec![0.0];
        for w in kept.windows(2) {
            at.push(at.last().unwrap() + w[0].distance(w[1]));
        }
        Ok(FloorPath { points: kept, at })
    }

    pub fn length(&self) -> f32 {
        *self.at.last().unwrap()
    }

    /// The point at arc length `s` (clamped to the path).
    pub fn point(&self, s: f32) -> Vec2 {
        let s = s.clamp(0.0, self.length());
        let i = (self.at.partition_point(|&a| a <= s).max(1) - 1).min(self.points.len() - 2);
        let span = self.at[i + 1] - self.at[i];
        let t = if span > 0.0 {
            (s - self.at[i]) / span
        } else {
            0.0
        };
        self.points[i].lerp(self.points[i + 1], t)
    }

    /// The point of the path nearest `r` between arc lengths `from` and `to`: its arc
    /// length and squared distance.
    pub fn project(&self, r: Vec2, from: f32, to: f32) -> (f32, f32) {
        let (from, to) = (from.clamp(0.0, self.length()), to.clamp(0.0, self.length()));
        let first = (self.at.partition_point(|&a| a <= from).max(1) - 1).min(self.points.len() - 2);
        let mut best = (from, r.distance_squared(self.point(from)));
        for i in first..self.points.len() - 1 {
            if self.at[i] > to {
                break;
            }
            let (a, b) = (self.points[i], self.points[i + 1]);
            let span = self.at[i + 1] - self.at[i];
            let t = ((r - a).dot(b - a) / (span * span)).clamp(0.0, 1.0);
            let s = (self.at[i] + t * span).clamp(from, to);
            let d = r.distance_squared(self.point(s));
            if d < best.1 {
                best = (s, d);
            }
        }
        best
    }

    /// The direction of the path at its start.
    pub fn start_direction(&self) -> Vec2 {
        (self.points[1] - self.points[0]).normalize()
    }
}

/// Where the search is: a node, its floor placement, the length travelled, the last
/// root point.
#[derive(Debug, Clone, Copy)]
struct State {
    node: usize,
    g: FloorAlign,
    s: f32,
    last: Vec2,
    frames: usize,
    cost: f64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Choice {
    /// Go on in the clip for this many frames.
    GoOn(usize),
    /// Take this transition.
    Take(usize),
}

struct Search<'a> {
    graph: &'a MotionGraph,
    /// Each global frame's root in its clip.
    roots: &'a [Vec3],
    leaving: &'a [Vec<usize>],
    path: &'a FloorPath,
    horizon: usize,
    rho: f32,
    step_max: f32,
    budget: usize,
    expanded: usize,
    best: f64,
    best_plan: Vec<Choice>,
    plan: Vec<Choice>,
}

impl Search<'_> {
    fn floor(p: Vec3) -> Vec2 {
        Vec2::new(p.x, p.z)
    }

    /// One frame at root point `r` added to state `st`.
    fn frame(&self, st: &mut State, r: Vec2) {
        // Progress is along the path, never back, at most two fastest steps a frame
        // (a path that comes back near itself is not skipped ahead).
        let (s, d) = self.path.project(r, st.s, st.s + 2.0 * self.step_max);
        let ds = s - st.s;
        st.s = s;
        st.cost += (d + self.rho * (self.step_max - ds.min(self.step_max))) as f64;
        st.last = r;
        st.frames += 1;
    }

    /// The state after `choice` from `st` (the frames it plays, to the horizon).
    fn apply(&self, st: &State, choice: Choice) -> State {
        let mut st = *st;
        match choice {
            Choice::GoOn(n) => {
                for _ in 0..n {
                    let r = Self::floor(st.g.apply(self.roots[st.node]));
                    self.frame(&mut st, r);
                    st.node += 1;
                }
            }
            Choice::Take(t) => {
                let tr = &self.graph.transitions[t];
                let k = self.graph.window;
                let arriving = st.g.then_after(&tr.align);
                for m in 0..k {
                    let a = Self::floor(st.g.apply(self.roots[tr.from + m]));
                    let b = Self::floor(arriving.apply(self.roots[tr.to + 1 + m - k]));
                    self.frame(&mut st, a.lerp(b, super::synth::blend_weight(m, k)));
                }
                st.g = arriving;
                st.node = tr.to + 1;
            }
        }
        st
    }

    /// The choices from a node: its transitions, and going on to the next node with
    /// a choice (or the horizon).
    fn choices(&self, st: &State, out: &mut Vec<Choice>) {
        out.clear();
        out.extend(self.leaving[st.node].iter().map(|&t| Choice::Take(t)));
        if self.graph.continues(st.node) {
            let mut n = 1;
            let mut f = st.node + 1;
            while st.frames + n < self.horizon
                && self.leaving[f].is_empty()
                && self.graph.continues(f)
            {
                n += 1;
                f += 1;
            }
            out.push(Choice::GoOn(n));
        }
    }

    fn dfs(&mut self, st: State) {
        if st.cost >= self.best {
            return;
        }
        if st.frames >= self.horizon || st.s >= self.path.length() {
            self.best = st.cost;
            self.best_plan.clone_from(&self.plan);
            return;
        }
        if self.expanded >= self.budget {
            return;
        }
        self.expanded += 1;
        let mut options = Vec::new();
        self.choices(&st, &mut options);
        let mut next: Vec<(State, Choice)> =
            options.iter().map(|&c| (self.apply(&st, c), c)).collect();
        // Cheapest per frame first.
        next.sort_by(|a, b| {
            let per = |x: &State| (x.cost - st.cost) / (x.frames - st.frames).max(1) as f64;
            per(&a.0).total_cmp(&per(&b.0))
        });
        for (n, c) in next {
            self.plan.push(c);
            self.dfs(n);
            self.plan.pop();
        }
    }

    /// The best walk from `st` a horizon ahead: its choices.
    fn best_from(&mut self, st: State) -> (f64, Vec<Choice>) {
        self.best = f64::INFINITY;
        self.best_plan.clear();
        self.plan.clear();
        self.expanded = 0;
        self.dfs(st);
        (self.best, std::mem::take(&mut self.best_plan))
    }
}

/// A walk through `graph` over `clips` (as [`super::synth::walk`] takes them) that
/// follows `path` (floor points x, z in the clips' units) from its start to its end.
pub fn follow(
    graph: &MotionGraph,
    clips: &[Clip],
    path: &FloorPath,
    options: &PathOptions,
) -> Result<(Clip, Report), MotionError> {
    let n = graph.kept.len();
    let kept: Vec<usize> = (0..n).filter(|&f| graph.kept[f]).collect();
    if kept.is_empty() {
        return Err(MotionError::NoCycle(graph.threshold));
    }
    let sk = clips[0].skeleton();
    let root = sk.roots().next().ok_or(MotionError::NoClips)?;
    let mut roots = Vec::with_capacity(n);
    let mut pos = Vec::new();
    for c in clips {
        pos.resize(c.num_frames() * sk.len(), Vec3::ZERO);
        c.world_positions(0..c.num_frames(), &mut pos)?;
        roots.extend(pos.chunks_exact(sk.len()).map(|p| p[root]));
    }
    if roots.len() != n {
        return Err(MotionError::Sources {
            expected: graph.starts.len() - 1,
            found: clips.len(),
        });
    }
    let step_max = (0..n.saturating_sub(1))
        .filter(|&f| graph.continues(f))
        .map(|f| Search::floor(roots[f + 1]).distance(Search::floor(roots[f])))
        .fold(0.0f32, f32::max)
        .max(1e-6);
    let horizon = ((options.horizon / graph.frame_time).round() as usize).max(graph.window + 1);
    let commit = ((options.commit / graph.frame_time).round() as usize).max(1);
    let cap = (options.max_seconds / graph.frame_time).round() as usize;
    let leaving = super::synth::leaving(graph);
    let mut search = Search {
        graph,
        roots: &roots,
        leaving: &leaving,
        path,
        horizon,
        rho: options.progress * crate::rig::rest_size(sk),
        step_max,
        budget: options.budget,
        expanded: 0,
        best: f64::INFINITY,
        best_plan: Vec::new(),
        plan: Vec::new(),
    };

    // The start: of up to 32 nodes spread over the graph, each laid at the path's
    // start facing along it (its root's direction of travel), the one whose best walk
    // a horizon ahead costs least.
    let dir = path.start_direction();
    let place = |node: usize| {
        let (c, _) = graph.locate(node);
        let ahead = (node + 5).min(graph.starts[c + 1] - 1);
        let (a, b) = (Search::floor(roots[node]), Search::floor(roots[ahead]));
        let v = if b.distance(a) > 1e-6 { b - a } else { Vec2::Y };
        // The turn that takes the clip's direction v onto the path's (R_y: x, z).
        let angle = v.x.atan2(v.y);
        let want = dir.x.atan2(dir.y);
        let turn = FloorAlign {
            angle: want - angle,
            x: 0.0,
            z: 0.0,
        };
        let r = turn.apply(roots[node]);
        let start = path.point(0.0);
        FloorAlign {
            angle: want - angle,
            x: start.x - r.x,
            z: start.y - r.z,
        }
    };
    let stride = (kept.len() / 32).max(1);
    let mut best: Option<(f64, usize, FloorAlign)> = None;
    for &node in kept.iter().step_by(stride) {
        let g = place(node);
        let st = State {
            node,
            g,
            s: 0.0,
            last: Search::floor(g.apply(roots[node])),
            frames: 0,
            cost: 0.0,
        };
        let (c, _) = search.best_from(st);
        if best.is_none_or(|b| c < b.0) {
            best = Some((c, node, g));
        }
    }
    let (_, start, g) = best.expect("at least one kept node");
    let mut walker = Walker::new(graph, clips, start, g, cap.min(1 << 16))?;
    let mut st = State {
        node: start,
        g,
        s: 0.0,
        last: Search::floor(g.apply(roots[start])),
        frames: 0,
        cost: 0.0,
    };
    let mut end = None;
    while walker.out < cap {
        let (_, plan) = search.best_from(State {
            frames: 0,
            cost: 0.0,
            ..st
        });
        if plan.is_empty() {
            return Err(MotionError::NoCycle(graph.threshold));
        }
        let before = walker.out;
        for c in plan {
            let next = search.apply(&State { frames: 0, ..st }, c);
            match c {
                Choice::GoOn(k) => (0..k).for_each(|_| walker.go_on()),
                Choice::Take(t) => walker.take(t),
            }
            st = State {
                frames: 0,
                cost: 0.0,
                ..next
            };
            if st.s >= path.length() && end.is_none() {
                end = Some(walker.out);
            }
            if walker.out - before >= commit || end.is_some() {
                break;
            }
        }
        if end.is_some() {
            break;
        }
    }
    walker.finish(end.unwrap_or(cap), options.plant_feet)
}
