//! The motion graph (Kovar et al. 2002, §3.2–3.3): a node is "about to play frame `f`"
//! of a clip (frames numbered one clip after the other); from it the clip goes on to
//! `f + 1`, and each transition `(i, j)` plays the blend of frames `i .. i+k` into
//! `j-k+1 ..= j` of another stretch and goes on at `j + 1`. Transitions are the local
//! minima of the distance matrix (no smaller neighbour among the eight around it)
//! below a threshold, except between overlapping windows of one clip; the graph is
//! then cut down to its largest strongly connected component (Tarjan's algorithm), so
//! that a walk can go on for ever: clip ends and stretches that no transition leads
//! back from are gone.

use super::align::{align, FloorAlign};
use super::distance::DistanceMatrix;
use super::MotionError;
use crate::clip::Clip;

/// How a graph is built.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GraphOptions {
    /// The frame rate the clips are resampled to first (`None`: as they are; they
    /// must then share one).
    pub fps: Option<f64>,
    /// The window `k`, in frames: the length of a transition's blend.
    pub window: usize,
    /// What the distance matrix measures (Kovar's windowed distance, or the plain pose
    /// distance for comparison).
    pub metric: super::distance::Metric,
    /// Largest distance (root mean square, the clips' units) of a transition; `None`:
    /// the median of the candidate local minima (the lower half kept: enough of
    /// the clips for the walk to turn, on the games105 clips).
    pub threshold: Option<f32>,
}

impl Default for GraphOptions {
    fn default() -> Self {
        GraphOptions {
            fps: Some(30.0),
            window: 10,
            metric: super::distance::Metric::Windowed,
            threshold: None,
        }
    }
}

/// A transition: the blend from the window starting at frame `from` into the window
/// ending at frame `to` (global frame numbers), then on at `to + 1`; `align` lays the
/// second window on the first (floor turn and shift).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transition {
    pub from: usize,
    pub to: usize,
    pub distance: f32,
    pub align: FloorAlign,
}

/// A motion graph over clips of one skeleton at one frame rate.
#[derive(Debug, Clone, PartialEq)]
pub struct MotionGraph {
    pub frame_time: f64,
    pub window: usize,
    pub threshold: f32,
    /// Where each clip's frames start, and the end.
    pub starts: Vec<usize>,
    /// Local minima below the threshold, before pruning.
    pub candidates: usize,
    /// The transitions within the largest strongly connected component, by `from`.
    pub transitions: Vec<Transition>,
    /// Whether each node (frame) is in that component.
    pub kept: Vec<bool>,
}

impl MotionGraph {
    /// The clips at the graph's frame rate (what [`MotionGraph::build`] works on and
    /// what [`super::synth`] plays).
    pub fn prepare(clips: &[Clip], options: &GraphOptions) -> Result<Vec<Clip>, MotionError> {
        let clips = same_rig(clips, options.fps)?;
        super::distance::check(&clips, options.window)?;
        Ok(clips)
    }

    /// The graph of `clips` (already at one frame rate: [`MotionGraph::prepare`]).
    pub fn build(clips: &[Clip], options: &GraphOptions) -> Result<MotionGraph, MotionError> {
        let k = options.window;
        let m = DistanceMatrix::with_metric(clips, k, options.metric)?;
        Self::from_matrix(clips, &m, options.threshold)
    }

    /// The graph from a distance matrix of `clips`.
    pub fn from_matrix(
        clips: &[Clip],
        m: &DistanceMatrix,
        threshold: Option<f32>,
    ) -> Result<MotionGraph, MotionError> {
        let (n, k) = (m.frames, m.window);
        let minima = local_minima(m);
        let threshold = threshold.unwrap_or_else(|| {
            let mut v: Vec<f32> = minima.iter().map(|&(_, _, d)| d).collect();
            v.sort_by(f32::total_cmp);
            v.get(v.len() / 2).copied().unwrap_or(0.0)
        });
        let chosen: Vec<(usize, usize, f32)> = minima
            .into_iter()
            .filter(|&(_, j, d)| d <= threshold && j + 1 < m.starts[m.locate(j).0 + 1])
            .collect();
        // Edges: on to the next frame of the clip, and the transitions.
        let mut out: Vec<Vec<usize>> = vec![Vec::new(); n];
        for f in 0..n {
            if f + 1 < m.starts[m.locate(f).0 + 1] {
                out[f].push(f + 1);
            }
        }
        for &(i, j, _) in &chosen {
            out[i].push(j + 1);
        }
        let comp = largest_component(&out);
        let Some(comp) = comp.filter(|c| c.iter().filter(|&&x| x).count() > 1) else {
            return Err(MotionError::NoCycle(threshold));
        };
        let pos = &m.positions;
        let jn = clips[0].num_joints();
        let transitions = chosen
            .iter()
            .filter(|&&(i, j, _)| comp[i] && comp[j + 1])
            .map(|&(i, j, d)| {
                let b0 = j + 1 - k;
                let (align, _) = align(&pos[i * jn..(i + k) * jn], &pos[b0 * jn..(j + 1) * jn]);
                Transition {
                    from: i,
                    to: j,
                    distance: d,
                    align,
                }
            })
            .collect();
        Ok(MotionGraph {
            frame_time: clips[0].frame_time(),
            window: k,
            threshold,
            starts: m.starts.clone(),
            candidates: chosen.len(),
            transitions,
            kept: comp,
        })
    }

    /// The clip of global frame `f`, and the frame in it.
    pub fn locate(&self, f: usize) -> (usize, usize) {
        super::locate(&self.starts, f)
    }

    /// Whether the graph holds together (one read from a file, say): a flag a frame,
    /// every transition's windows inside their clips, both its ends kept.
    pub fn check(&self) -> Result<(), String> {
        let n = *self.starts.last().ok_or("no clips")?;
        if self.kept.len() != n || self.window < 2 {
            return Err(format!(
                "{} frame flags for {n} frames, window {}",
                self.kept.len(),
                self.window
            ));
        }
        for t in &self.transitions {
            if t.from >= n || t.to + 1 >= n {
                return Err(format!(
                    "a transition from frame {} to {} beyond the {n} frames",
                    t.from, t.to
                ));
            }
            let (a, b) = (self.locate(t.from).0, self.locate(t.to).0);
            let ok = t.from + self.window <= self.starts[a + 1]
                && t.to + 1 >= self.starts[b] + self.window
                && t.to + 1 < self.starts[b + 1]
                && self.kept[t.from]
                && self.kept[t.to + 1]
                && t.align.angle.is_finite()
                && t.align.x.is_finite()
                && t.align.z.is_finite();
            if !ok {
                return Err(format!(
                    "the transition from frame {} to {} does not fit its clips or the kept frames",
                    t.from, t.to
                ));
            }
        }
        Ok(())
    }

    /// Whether frame `f`'s clip goes on to `f + 1` inside the graph.
    pub fn continues(&self, f: usize) -> bool {
        f + 1 < self.starts[self.locate(f).0 + 1] && self.kept[f + 1]
    }
}

/// `clips` with their joints in the order of the first clip's (one rig: the same
/// names and parents) and, with `fps`, resampled to it.
pub fn same_rig(clips: &[Clip], fps: Option<f64>) -> Result<Vec<Clip>, MotionError> {
    let first = clips.first().ok_or(MotionError::NoClips)?;
    clips
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let c = in_order_of(c, first.skeleton()).ok_or(MotionError::Skeleton(i))?;
            Ok(match fps {
                Some(fps) => c.resample(fps)?,
                None if (c.frame_time() - first.frame_time()).abs() > 1e-6 * first.frame_time() => {
                    return Err(MotionError::FrameRate {
                        clip: i,
                        found: c.fps(),
                        expected: first.fps(),
                    })
                }
                None => c,
            })
        })
        .collect()
}

/// `clip` with its joints in the order of `skeleton` when both are one rig: the same
/// joint names, each under the same parent (BVH files of one rig may list the
/// hierarchy in another order); `None` otherwise. Each clip keeps its own offsets.
pub fn in_order_of(clip: &Clip, skeleton: &crate::skeleton::Skeleton) -> Option<Clip> {
    let sk = clip.skeleton();
    if sk.same_hierarchy(skeleton) {
        return Some(clip.clone());
    }
    if sk.len() != skeleton.len() {
        return None;
    }
    // For each joint of `skeleton`, where it is in `clip`.
    let map: Vec<usize> = (0..skeleton.len())
        .map(|j| sk.find(skeleton.name(j)))
        .collect::<Option<_>>()?;
    for (j, &m) in map.iter().enumerate() {
        let want = skeleton.parent(j).map(|p| skeleton.name(p));
        if sk.parent(m).map(|p| sk.name(p)) != want {
            return None;
        }
    }
    let n = sk.len();
    let mut rot = Vec::with_capacity(clip.rotations().len());
    let mut tr = Vec::with_capacity(clip.translations().len());
    for f in 0..clip.num_frames() {
        let p = clip.frame(f);
        rot.extend(map.iter().map(|&m| p.rotations[m]));
        tr.extend(map.iter().map(|&m| p.translations[m]));
    }
    debug_assert_eq!(rot.len(), clip.num_frames() * n);
    Clip::new(skeleton.clone(), clip.frame_time(), rot, tr).ok()
}

/// The local minima of the matrix (no smaller valid value among the eight around),
/// leaving out pairs of overlapping windows of one clip: `(i, j, distance)`.
fn local_minima(m: &DistanceMatrix) -> Vec<(usize, usize, f32)> {
    let (n, k) = (m.frames, m.window);
    let mut out = Vec::new();
    for i in 0..n {
        let ci = m.locate(i).0;
        for j in 0..n {
            let d = m.get(i, j);
            if !d.is_finite() {
                continue;
            }
            let b0 = j + 1 - k;
            if i.abs_diff(b0) < k && m.locate(j).0 == ci {
                continue;
            }
            let mut least = true;
            'around: for di in -1i64..=1 {
                for dj in -1i64..=1 {
                    let (a, b) = (i as i64 + di, j as i64 + dj);
                    if (di, dj) == (0, 0) || a < 0 || b < 0 || a >= n as i64 || b >= n as i64 {
                        continue;
                    }
                    let e = m.get(a as usize, b as usize);
                    if e.is_finite() && e < d {
                        least = false;
                        break 'around;
                    }
                }
            }
            if least {
                out.push((i, j, d));
            }
        }
    }
    out
}

/// The largest strongly connected component of the graph `out` (adjacency lists), as
/// a flag per node, by Tarjan's algorithm without recursion; `None` for no nodes.
pub fn largest_component(out: &[Vec<usize>]) -> Option<Vec<bool>> {
    let n = out.len();
    const NONE: usize = usize::MAX;
    let (mut index, mut low) = (vec![NONE; n], vec![0usize; n]);
    let mut on_stack = vec![false; n];
    let (mut stack, mut next) = (Vec::new(), 0usize);
    let mut best: Vec<usize> = Vec::new();
    for root in 0..n {
        if index[root] != NONE {
            continue;
        }
        // The call stack: (node, which edge next).
        let mut calls = vec![(root, 0usize)];
        index[root] = next;
        low[root] = next;
        next += 1;
        stack.push(root);
        on_stack[root] = true;
        while let Some(&mut (v, ref mut e)) = calls.last_mut() {
            if *e < out[v].len() {
                let w = out[v][*e];
                *e += 1;
                if index[w] == NONE {
                    index[w] = next;
                    low[w] = next;
                    next += 1;
                    stack.push(w);
                    on_stack[w] = true;
                    calls.push((w, 0));
                } else if on_stack[w] {
                    low[v] = low[v].min(index[w]);
                }
                continue;
            }
            calls.pop();
            if let Some(&(u, _)) = calls.last() {
                low[u] = low[u].min(low[v]);
            }
            if low[v] == index[v] {
                let mut comp = Vec::new();
                loop {
                    let w = stack.pop().expect("v is on the stack");
                    on_stack[w] = false;
                    comp.push(w);
                    if w == v {
                        break;
                    }
                }
                if comp.len() > best.len() {
                    best = comp;
                }
            }
        }
    }
    if n == 0 {
        return None;
    }
    let mut kept = vec![false; n];
    for v in best {
        kept[v] = true;
    }
    Some(kept)
}
