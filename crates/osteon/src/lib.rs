//! osteon: skeleton-based character animation.
//!
//! The layers, bottom up:
//! - [`math`]: transforms, Euler angles, slerp, dual quaternions, SIMD helpers
//!   (batched sines and cosines, register transposes); [`cpu`] picks the kernels.
//! - [`skeleton`] (the joint tree as flat arrays), [`channels`] (BVH channel layouts),
//!   [`pose`] (forward kinematics, pose distance), [`clip`] (frames, sampling,
//!   resampling, world positions of many frames), [`mesh`] (triangle meshes).
//! - [`io`]: BVH in and out (`io::bvh`), glTF 2.0 in and out with its time, node
//!   hierarchy, materials and images as the specification reads them (`io::gltf`),
//!   OBJ (`io::obj`), atomic writes.
//! - [`skin`]: skin weights, palettes, linear blend and dual quaternion skinning
//!   (allocation-free kernels on caller-owned buffers, AVX2 when present).
//! - [`ik`]: inverse kinematics on chains (two-bone, FABRIK, CCD) with joint limits.
//! - [`rig`]: a body around any skeleton, weights by distance and by bone heat, fitting
//!   a skeleton into a mesh.
//! - [`skeletonize`]: a skeleton for a bare mesh (mesh contraction to a curve
//!   skeleton, a humanoid template fitted into it); [`retarget`]: clips carried onto
//!   another skeleton by joint names.
//! - [`dataset`] (feature `dataset`): corpora of capture files to training arrays in
//!   a Zarr store with a Parquet manifest.
//! - [`deform`]: deformers besides skinning (free-form deformation, skinned lattices).
//! - [`volumes`]: bounding volumes per bone (capsules, boxes), ray picking, contacts.
//! - [`builtin`]: clips, characters and pictures made by code for demos and tests.
//!
//! The front ends (the `osteon` command line, the viewer's server, the Python module)
//! hold no animation math: they call these.
//!
//! Conventions: right-handed, Y up, the file's own units; BVH Euler angles are
//! intrinsic, multiplied in the channel order the file gives, degrees in files and
//! radians inside.
//!
//! ```no_run
//! use osteon::io::bvh::read_bvh;
//! use osteon::{forward_kinematics, glam::Mat4, Pose, Wrap};
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let bvh = read_bvh("walk.bvh")?; // clip + warnings (the core never prints)
//! let clip = &bvh.clip;
//! let sk = clip.skeleton(); // flat arrays, parents[i] < i
//! let mut model = vec![Mat4::IDENTITY; sk.len()];
//! forward_kinematics(sk, clip.frame(10), &mut model)?; // caller-owned buffer
//! let mut pose = Pose::identity(sk.len());
//! clip.sample(1.25, Wrap::Loop, &mut pose)?; // slerp on the shortest arc
//! forward_kinematics(sk, pose.as_ref(), &mut model)?;
//! let half = clip.resample(60.0)?.trim(1.0, 3.0)?;
//! osteon::io::bvh::write_bvh("out.bvh", &half)?;
//! # Ok(())
//! # }
//! ```

// Index loops read best in kernels that walk several parallel arrays at once.
#![allow(clippy::needless_range_loop)]

pub mod builtin;
pub mod channels;
pub mod clip;
pub mod cpu;
#[cfg(feature = "dataset")]
pub mod dataset;
pub mod deform;
pub mod ik;
pub mod io;
pub mod math;
pub mod memory;
pub mod mesh;
mod model_matrices;
pub mod motion;
pub mod parallel;
pub mod pose;
pub mod retarget;
pub mod rig;
pub mod skeleton;
pub mod skeletonize;
pub mod skin;
pub mod volumes;
mod world_positions;

pub use channels::{Channel, ChannelLayout};
pub use clip::{Clip, ClipError, PositionMode, Wrap};
pub use glam;
pub use math::{Axis, Transform};
pub use mesh::{EdgeReport, Mesh, MeshError};
pub use pose::{forward_kinematics, pose_distance, rest_model, Pose, PoseError, PoseRef};
pub use skeleton::{JointDef, Skeleton, SkeletonError};
