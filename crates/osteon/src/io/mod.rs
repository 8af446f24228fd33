//! Reading and writing files: BVH motion capture, OBJ meshes, glTF 2.0.

pub mod atomic;
pub mod bvh;
mod error;
pub mod gltf;
pub mod number;
pub mod obj;
pub mod png;

pub use error::{Error, ParseError};
