//! The windowed point-cloud distance between frames (Kovar et al. 2002, §3.1): for a
//! transition from frame `i` of one clip to frame `j` of another, the joint positions
//! of frames `i .. i+k` against those of `j-k+1 ..= j`, the second cloud laid on the
//! first by the best turn and floor shift ([`super::align`]); the root mean square
//! distance after it, in the clips' units.
//!
//! Every sum the closed form needs is a sum over the window of per-frame-pair sums,
//! `P(f, g) = Σ_joints (x_f x_g + z_f z_g)`, `Q(f, g) = Σ (x_f z_g - z_f x_g)`,
//! `Y(f, g) = Σ y_f y_g`: these three `N × N` matrices are computed once (f64, rows on
//! all cores), then each window pair adds `k` of them along a diagonal. All joints
//! weigh the same, and so do the window's frames.

use super::align::Sums;
use super::MotionError;
use crate::clip::Clip;
use glam::Vec3;

/// Distances between the windows of a set of clips (frames numbered one clip after
/// the other).
#[derive(Debug, Clone, PartialEq)]
pub struct DistanceMatrix {
    /// Frames in all, and the window.
    pub frames: usize,
    pub window: usize,
    /// Where each clip's frames start, and the end (`clips + 1` entries).
    pub starts: Vec<usize>,
    /// `d[i * frames + j]`: from the window starting at `i` to the window ending at
    /// `j`; NaN where a window would leave its clip.
    pub d: Vec<f32>,
    /// Every joint's model position at every frame (`frames × joints`), what the
    /// distances were computed from (transitions are aligned on them).
    pub positions: Vec<Vec3>,
}

/// Every joint's model position at every frame of `clips`, one clip after the other.
pub fn positions(clips: &[Clip]) -> Result<Vec<Vec3>, MotionError> {
    let mut out = Vec::new();
    for c in clips {
        let start = out.len();
        out.resize(start + c.num_frames() * c.num_joints(), Vec3::ZERO);
        c.world_positions(0..c.num_frames(), &mut out[start..])?;
    }
    Ok(out)
}

impl DistanceMatrix {
    /// The distances between all windows of `clips` (one skeleton), window `k` frames.
    pub fn new(clips: &[Clip], k: usize) -> Result<DistanceMatrix, MotionError> {
        check(clips, k)?;
        let j = clips[0].num_joints();
        let pos = positions(clips)?;
        let n = pos.len() / j;
        let mut starts = vec![0];
        for c in clips {
            starts.push(starts.last().unwrap() + c.num_frames());
        }
        // Coordinates a frame, f64, structure of arrays.
        let coord = |f: fn(Vec3) -> f32| -> Vec<f64> { pos.iter().map(|&p| f(p) as f64).collect() };
        let (xs, ys, zs) = (coord(|p| p.x), coord(|p| p.y), coord(|p| p.z));
        // Per-frame sums, and their running totals for window sums.
        let run = |v: Vec<f64>| -> Vec<f64> {
            let mut acc = vec![0.0; n + 1];
            for f in 0..n {
                acc[f + 1] = acc[f] + v[f];
            }
            acc
        };
        let per =
            |g: &dyn Fn(usize) -> f64| (0..n).map(|f| (0..j).map(|q| g(f * j + q)).sum()).collect();
        let sx = run(per(&|i| xs[i]));
        let sz = run(per(&|i| zs[i]));
        let sq = run(per(&|i| xs[i] * xs[i] + ys[i] * ys[i] + zs[i] * zs[i]));
        // P, Q, Y of every pair of frames, a row at a time.
        let rows = crate::parallel::map_range(0..n, n >= 64, |f| {
            let (af, yf, zf) = (
                &xs[f * j..(f + 1) * j],
                &ys[f * j..(f + 1) * j],
                &zs[f * j..(f + 1) * j],
            );
            let mut row = vec![[0.0f64; 3]; n];
            for (g, out) in row.iter_mut().enumerate() {
                let (bx, by, bz) = (
                    &xs[g * j..(g + 1) * j],
                    &ys[g * j..(g + 1) * j],
                    &zs[g * j..(g + 1) * j],
                );
                let (mut p, mut q, mut y) = (0.0, 0.0, 0.0);
                for t in 0..j {
                    p += af[t] * bx[t] + zf[t] * bz[t];
                    q += af[t] * bz[t] - zf[t] * bx[t];
                    y += yf[t] * by[t];
                }
                *out = [p, q, y];
            }
            row
        });
        let clip_of = |f: usize| starts.partition_point(|&s| s <= f) - 1;
        let w = (k * j) as f64;
        let d = crate::parallel::map_range(0..n, n >= 64, |i| {
            let mut out = vec![f32::NAN; n];
            let ci = clip_of(i);
            if i + k > starts[ci + 1] {
                return out;
            }
            for (jj, o) in out.iter_mut().enumerate() {
                let cj = clip_of(jj);
                if jj + 1 < starts[cj] + k {
                    continue;
                }
                let b0 = jj + 1 - k;
                let (mut p, mut q, mut y) = (0.0, 0.0, 0.0);
                for m in 0..k {
                    let [a, b, c] = rows[i + m][b0 + m];
                    p += a;
                    q += b;
                    y += c;
                }
                let s = Sums {
                    w,
                    ax: sx[i + k] - sx[i],
                    az: sz[i + k] - sz[i],
                    bx: sx[jj + 1] - sx[b0],
                    bz: sz[jj + 1] - sz[b0],
                    aa: sq[i + k] - sq[i],
                    bb: sq[jj + 1] - sq[b0],
                    p,
                    q,
                    y,
                };
                *o = (s.solve().1 / w).sqrt() as f32;
            }
            out
        });
        Ok(DistanceMatrix {
            frames: n,
            window: k,
            starts,
            d: d.concat(),
            positions: pos,
        })
    }

    pub fn get(&self, i: usize, j: usize) -> f32 {
        self.d[i * self.frames + j]
    }

    /// The clip of global frame `f`, and the frame in it.
    pub fn locate(&self, f: usize) -> (usize, usize) {
        let c = self.starts.partition_point(|&s| s <= f) - 1;
        (c, f - self.starts[c])
    }
}

/// Clips of one skeleton, each at least a window long.
pub(crate) fn check(clips: &[Clip], k: usize) -> Result<(), MotionError> {
    let first = clips.first().ok_or(MotionError::NoClips)?;
    if k < 2 {
        return Err(MotionError::Window(k));
    }
    for (i, c) in clips.iter().enumerate() {
        if !c.skeleton().same_hierarchy(first.skeleton()) {
            return Err(MotionError::Skeleton(i));
        }
        if c.num_frames() < k + 1 {
            return Err(MotionError::Short {
                clip: i,
                frames: c.num_frames(),
                window: k,
            });
        }
    }
    Ok(())
}
