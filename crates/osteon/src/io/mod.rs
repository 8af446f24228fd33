//! Reading and writing files: BVH motion capture, OBJ meshes, glTF 2.0, PC2 point
//! caches.

pub mod atomic;
pub mod bvh;
mod error;
pub mod gltf;
pub mod number;
pub mod obj;
pub mod pc2;
pub mod png;

pub use error::{Error, ParseError};
