//! Reading and writing files: BVH motion capture (more formats follow).

pub mod atomic;
pub mod bvh;
mod error;
pub mod number;

pub use error::{Error, ParseError};
