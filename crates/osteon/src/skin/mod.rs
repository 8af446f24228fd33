//! Skinning: vertices deformed by a skeleton's pose through per-vertex weights.
//!
//! Every method reads a palette, one matrix per joint, `M_j = P_j B_j^-1` (the joint's
//! model matrix in the pose times the inverse of its model matrix in the bind pose),
//! and writes vertex buffers the caller owns. Kernels follow the job shape: the sizes
//! are checked first, then the run neither allocates nor panics.

pub mod deform;
pub mod dqs;
pub mod lbs;
mod palette;
mod simd;
mod weights;

pub use deform::{Method, Rig};
pub use dqs::{dqs, DqsPalette};
pub use lbs::{lbs, NormalMode};
pub use palette::{palette, rest_inverse_bind};
pub use weights::{SkinWeights, WeightsError, MAX_INFLUENCES};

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

/// The checks every kernel makes before running.
pub(crate) fn check_inputs(
    palette_len: usize,
    weights: &SkinWeights,
    positions: usize,
    normals: usize,
    out_positions: usize,
    out_normals: usize,
) -> Result<(), SkinError> {
    let v = weights.num_vertices();
    check_len("positions", v, positions)?;
    check_len("position output", v, out_positions)?;
    if normals > 0 || out_normals > 0 {
        check_len("normals", v, normals)?;
        check_len("normal output", v, out_normals)?;
    }
    if let Some(j) = weights.max_joint() {
        if j >= palette_len {
            return Err(SkinError::Joint {
                joint: j,
                palette: palette_len,
            });
        }
    }
    Ok(())
}
