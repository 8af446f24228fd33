//! Skinning: vertices deformed by a skeleton's pose through per-vertex weights.
//!
//! Every method reads a palette, one matrix per joint, `M_j = P_j B_j^-1` (the joint's
//! model matrix in the pose times the inverse of its model matrix in the bind pose),
//! and writes vertex buffers the caller owns. Kernels follow the job shape: the sizes
//! are checked first, then the run neither allocates nor panics.

pub mod cor;
pub mod deform;
pub mod delta_mush;
pub mod direct_delta_mush;
pub mod dqs;
pub mod lbs;
mod palette;
mod simd;
mod simd512;
#[cfg(test)]
pub(crate) mod testing;
mod weights;

pub use cor::{centers_of_rotation, cor, CorOptions, CorPalette};
pub use deform::{skin_mesh, Method, Prepared, Rig};
pub use delta_mush::{DeltaMush, MushScratch};
pub use direct_delta_mush::DirectDeltaMush;
pub use dqs::{dqs, DqsPalette};
pub use lbs::{lbs, lbs_directions, NormalMode};
pub use palette::{palette, rest_inverse_bind};
pub use weights::{SkinWeights, WeightsError, MAX_INFLUENCES};

use glam::Vec3;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SkinError {
    #[error("{what} has {found} entries, expected {expected}")]
    Length {
        what: &'static str,
        expected: usize,
        found: usize,
    },
    #[error("the weights refer to joint {joint}, the palette has {palette} matrices")]
    Joint { joint: usize, palette: usize },
}

pub(crate) fn check_len(
    what: &'static str,
    expected: usize,
    found: usize,
) -> Result<(), SkinError> {
    if expected == found {
        Ok(())
    } else {
        Err(SkinError::Length {
            what,
            expected,
            found,
        })
    }
}

/// The inputs of one skinning call, checked against each other and the palette: `k`
/// influences per vertex in `joints` and `weights`, every joint below the palette's
/// length, `normals` empty or one per vertex. Kernels take it, so that they can read
/// without bounds checks.
pub(crate) struct Batch<'a> {
    pub k: usize,
    pub joints: &'a [u16],
    pub weights: &'a [f32],
    pub positions: &'a [Vec3],
    pub normals: &'a [Vec3],
}

/// The outputs matching a [`Batch`]: one position per vertex, and one normal per
/// vertex when the batch has normals (else empty).
pub(crate) struct Out<'a> {
    pub positions: &'a mut [Vec3],
    pub normals: &'a mut [Vec3],
}

/// Checks the sizes and the joint indices once, before any kernel runs.
pub(crate) fn prepare<'a, 'b>(
    palette_len: usize,
    weights: &'a SkinWeights,
    positions: &'a [Vec3],
    normals: &'a [Vec3],
    out_positions: &'b mut [Vec3],
    out_normals: &'b mut [Vec3],
) -> Result<(Batch<'a>, Out<'b>), SkinError> {
    let v = weights.num_vertices();
    check_len("positions", v, positions.len())?;
    check_len("position output", v, out_positions.len())?;
    if !normals.is_empty() || !out_normals.is_empty() {
        check_len("normals", v, normals.len())?;
        check_len("normal output", v, out_normals.len())?;
    }
    if let Some(j) = weights.max_joint() {
        if j >= palette_len {
            return Err(SkinError::Joint {
                joint: j,
                palette: palette_len,
            });
        }
    }
    let batch = Batch {
        k: weights.k(),
        joints: weights.joints(),
        weights: weights.weights(),
        positions,
        normals,
    };
    Ok((
        batch,
        Out {
            positions: out_positions,
            normals: out_normals,
        },
    ))
}

/// The vertices of a batch and its outputs from `from` on: what a kernel working in
/// whole blocks leaves to another.
pub(crate) fn tail<'a, 'b>(
    b: &Batch<'a>,
    out: &'b mut Out<'_>,
    from: usize,
) -> (Batch<'a>, Out<'b>) {
    let with_normals = !b.normals.is_empty();
    (
        b.range(from, b.positions.len()),
        Out {
            positions: &mut out.positions[from..],
            normals: if with_normals {
                &mut out.normals[from..]
            } else {
                &mut []
            },
        },
    )
}

impl<'a> Batch<'a> {
    /// Vertices `a..b` of the batch.
    fn range(&self, a: usize, b: usize) -> Batch<'a> {
        let k = self.k;
        Batch {
            k,
            joints: &self.joints[a * k..b * k],
            weights: &self.weights[a * k..b * k],
            positions: &self.positions[a..b],
            normals: if self.normals.is_empty() {
                &[]
            } else {
                &self.normals[a..b]
            },
        }
    }
}

/// Runs `kernel` on chunks of 4k vertices over threads (rayon); a batch of fewer than
/// 16k vertices in one piece here (the same numbers either way).
#[cfg(feature = "parallel")]
pub(crate) fn par_for_each(
    batch: Batch<'_>,
    out: Out<'_>,
    kernel: impl Fn(&Batch<'_>, &mut Out<'_>) + Sync,
) {
    const CHUNK: usize = 4 * 1024;
    // Below a few chunks, waking the other threads costs more than they save.
    if batch.positions.len() < 4 * CHUNK {
        let mut out = out;
        kernel(&batch, &mut out);
        return;
    }
    par_pieces(out, CHUNK, |first, o| {
        kernel(&batch.range(first, first + o.positions.len()), o)
    });
}

/// Runs `kernel(first, out)` over threads (rayon) on the outputs in pieces of `chunk`
/// vertices, `first` the piece's first vertex (the kernel reads its inputs from
/// there); normals split alongside the positions when there are any.
#[cfg(feature = "parallel")]
pub(crate) fn par_pieces(out: Out<'_>, chunk: usize, kernel: impl Fn(usize, &mut Out<'_>) + Sync) {
    use rayon::prelude::*;
    if out.normals.is_empty() {
        out.positions
            .par_chunks_mut(chunk)
            .enumerate()
            .for_each(|(c, p)| {
                kernel(
                    c * chunk,
                    &mut Out {
                        positions: p,
                        normals: &mut [],
                    },
                )
            });
    } else {
        out.positions
            .par_chunks_mut(chunk)
            .zip(out.normals.par_chunks_mut(chunk))
            .enumerate()
            .for_each(|(c, (p, n))| {
                kernel(
                    c * chunk,
                    &mut Out {
                        positions: p,
                        normals: n,
                    },
                )
            });
    }
}
