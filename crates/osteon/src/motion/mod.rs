//! Motion graphs (Kovar, Gleicher and Pighin 2002): captured clips cut where two
//! stretches of motion are close, connected, and walked to make motion nobody
//! captured.
//!
//! - [`align`]: the rigid motion in the floor plane (a turn about the vertical and a
//!   floor translation) that best lays one point cloud on another, in closed form;
//! - [`distance`]: the windowed point-cloud distance between every pair of frames of
//!   a set of clips, after that alignment;
//! - [`graph`]: transitions at the distance matrix's local minima below a threshold,
//!   the graph pruned to its largest strongly connected component;
//! - [`synth`]: a random walk through the graph, transitions blended over the window;
//! - [`path`]: a walk that follows a path on the floor, by branch and bound;
//! - [`picture`]: the distance matrix as a PNG, transitions marked;
//! - [`file`]: a graph saved as JSON and read back with its sources;
//!
//! and motion matching (Clavet 2016):
//!
//! - [`features`]: the feature database, a row a frame;
//! - [`search`]: exact nearest neighbours over it, pruned by bounding boxes;
//! - [`inertialize`]: switches without pops, by decaying spring offsets;
//! - [`controller`]: a character steered by a wanted velocity and facing;
//! - [`mirror`]: clips mirrored left to right (right turns from left ones).

pub mod align;
pub mod controller;
pub mod distance;
pub mod features;
pub mod file;
pub mod graph;
pub mod inertialize;
pub mod mirror;
pub mod path;
pub mod picture;
pub mod search;
pub mod synth;

pub use align::FloorAlign;
pub use controller::{Controller, ControllerOptions, Steer};
pub use distance::DistanceMatrix;
pub use features::{MatchingDatabase, MatchingOptions};
pub use graph::{GraphOptions, MotionGraph, Transition};
pub use synth::{Report, Segment, UsedTransition};

/// The clip of global frame `f` (frames numbered one clip after the other, clip `c`
/// starting at `starts[c]`, the end last), and the frame in it.
pub fn locate(starts: &[usize], f: usize) -> (usize, usize) {
    let c = starts.partition_point(|&s| s <= f) - 1;
    (c, f - starts[c])
}

/// Whether the window of `k` frames starting at global frame `i` lies in one clip.
pub(crate) fn window_leaves(starts: &[usize], k: usize, i: usize) -> bool {
    i + k <= starts[locate(starts, i).0 + 1]
}

/// Whether the window of `k` frames ending at global frame `e` lies in one clip.
pub(crate) fn window_arrives(starts: &[usize], k: usize, e: usize) -> bool {
    e + 1 >= starts[locate(starts, e).0] + k
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MotionError {
    #[error("a motion graph needs at least one clip")]
    NoClips,
    #[error("clip {0} has another skeleton than clip 0 (joint names and parents must agree)")]
    Skeleton(usize),
    #[error("the window must be at least 2 frames, found {0}")]
    Window(usize),
    #[error("clip {clip} has {frames} frames: fewer than the window ({window}) needs")]
    Short {
        clip: usize,
        frames: usize,
        window: usize,
    },
    #[error("{0}")]
    Clip(#[from] crate::clip::ClipError),
    #[error("the graph has no cycle: no transition below the threshold {0} connects its clips into a loop (try a larger --threshold)")]
    NoCycle(f32),
    #[error("{0}")]
    File(String),
    #[error("{0}")]
    Body(String),
    #[error("{0}")]
    Path(String),
    #[error("clip {clip} plays at {found} frames per second, clip 0 at {expected}: give a frame rate to resample them to")]
    FrameRate {
        clip: usize,
        found: f64,
        expected: f64,
    },
    #[error("the graph was built from {expected} clips, found {found}")]
    Sources { expected: usize, found: usize },
}
