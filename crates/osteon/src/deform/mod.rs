//! Ways to move a surface besides skinning, one method a file with its equation in
//! the doc comment:
//! - [`morph`]: blend shapes (morph targets), sparse, before skinning; [`scene`]: a
//!   glTF scene's meshes at a time, morphed and placed, in world space;
//! - [`sequence`]: mesh sequences (PC2, OBJ folders, glTF morph animation) read and
//!   written, any glTF animation baked to one;
//! - [`ffd`]: free-form deformation (Sederberg and Parry 1986), a lattice's control
//!   points moving every point inside it by the trivariate Bernstein form;
//! - [`skinned_lattice`]: skinning + FFD: the lattice's control points skinned to the
//!   skeleton, the mesh following the deformed lattice (one lattice around a
//!   character, or a region lattice around a joint blended into plain skinning);
//! - [`wrinkles`]: dynamic wrinkles (Larboulette and Cani 2004), folds that rise
//!   where the skin is compressed so that a curve across them keeps its rest length;
//! - [`jiggle`]: secondary motion, each vertex a damped spring toward its skinned
//!   position, stepped exactly (stable at any frame time);
//! - [`muscles`]: muscles between two bones that keep their volume and push the skin
//!   out where they swell;
//! - [`ssdr`]: the way back from a mesh sequence to a skinned rig (Smooth Skinning
//!   Decomposition with Rigid bones, Le and Deng 2012).

pub mod ffd;
pub mod jiggle;
pub mod morph;
pub mod muscles;
pub mod scene;
pub mod sequence;
pub mod skinned_lattice;
pub mod ssdr;
pub mod wrinkles;

pub use ffd::{ffd, Embedding, Lattice};
pub use jiggle::{soft_parts, strength_from_joints, Jiggle, JiggleOptions};
pub use morph::{morph_mesh, MorphTargets, SparseTarget};
pub use muscles::{humanoid_muscles, Muscle, Muscles};
pub use skinned_lattice::SkinnedLattice;
pub use ssdr::{fit_rig, FitOptions, FittedRig};
pub use wrinkles::{Wrinkle, Wrinkles};

use glam::Vec3;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DeformError {
    #[error("a lattice box needs min < max on every axis and finite corners, got {min} to {max}")]
    Box { min: Vec3, max: Vec3 },
    #[error("lattice divisions must be 1 to 32 on each axis, got {0:?}")]
    Divisions([usize; 3]),
    #[error("no points to put a lattice around")]
    NoPoints,
    #[error("{what}: expected {expected}, found {found}")]
    Length {
        what: &'static str,
        expected: usize,
        found: usize,
    },
    #[error("{0}")]
    Fit(String),
    #[error("{0}")]
    Skin(#[from] crate::skin::SkinError),
    #[error("{0}")]
    Weights(#[from] crate::skin::WeightsError),
}
