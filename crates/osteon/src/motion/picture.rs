//! The distance matrix as a picture (the paper's figure 2): light where two windows
//! are close, dark where far (up to the 95th percentile; beyond is black), windows
//! that would leave their clip in dark blue, clip boundaries as grey lines, the
//! graph's transitions as red dots. At most `size` pixels a side: each pixel shows
//! the smallest distance of the cells it covers, so that minima stay visible.

use super::distance::DistanceMatrix;
use super::graph::MotionGraph;

/// The picture's side in pixels and its RGB pixels, rows top first (row `i`: from the
/// window starting at frame `i`).
pub fn matrix_picture(m: &DistanceMatrix, g: &MotionGraph, size: usize) -> (usize, Vec<[u8; 3]>) {
    let n = m.frames;
    let side = n.min(size.max(1));
    let cell = |p: usize| p * n / side;
    let mut finite: Vec<f32> = m.d.iter().copied().filter(|d| d.is_finite()).collect();
    finite.sort_by(f32::total_cmp);
    let top = finite
        .get(finite.len() * 95 / 100)
        .copied()
        .unwrap_or(1.0)
        .max(1e-12);
    let mut rgb = vec![[0u8; 3]; side * side];
    for py in 0..side {
        for px in 0..side {
            let mut least = f32::INFINITY;
            for i in cell(py)..cell(py + 1).max(cell(py) + 1) {
                for j in cell(px)..cell(px + 1).max(cell(px) + 1) {
                    least = least.min(m.get(i, j));
                }
            }
            rgb[py * side + px] = if least.is_finite() {
                let v = (255.0 * (1.0 - (least / top).min(1.0))) as u8;
                [v, v, v]
            } else {
                [20, 30, 70]
            };
        }
    }
    let to_px = |f: usize| (f * side / n).min(side - 1);
    for &s in &m.starts[1..m.starts.len() - 1] {
        let p = to_px(s);
        for q in 0..side {
            rgb[p * side + q] = [110, 110, 110];
            rgb[q * side + p] = [110, 110, 110];
        }
    }
    for t in &g.transitions {
        let (y, x) = (to_px(t.from) as i64, to_px(t.to) as i64);
        for dy in -1..=1 {
            for dx in -1..=1 {
                let (a, b) = (y + dy, x + dx);
                if a >= 0 && b >= 0 && (a as usize) < side && (b as usize) < side {
                    rgb[a as usize * side + b as usize] = [230, 30, 30];
                }
            }
        }
    }
    (side, rgb)
}
