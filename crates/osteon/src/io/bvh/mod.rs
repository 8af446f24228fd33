//! BVH motion capture: a `HIERARCHY` of joints with OFFSETs and CHANNELS, then a
//! `MOTION` section of one line of channel values per frame.
//!
//! The reader takes the format as real files write it: tokens rather than lines in the
//! hierarchy, any line endings, any letter case in keywords, several roots, channels
//! on any joint. Frame-count mismatches and other doubtful but readable things come
//! back as [`Warning`]s with the clip; the core never prints.

mod frame_scan;
mod read;
mod write;

pub use read::{parse_bvh, parse_bvh_careful, read_bvh, read_bvh_with, validate_bvh, Bvh, Report};
pub use write::{with_bvh_channels, write_bvh, write_bvh_to};

use crate::clip::PositionMode;
use std::fmt;

/// What to do with a doubtful but readable input.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Policy {
    /// Stop with an error.
    Error,
    /// Go on, and say so in a warning.
    Warn,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ReadOptions {
    /// How position channels combine with the OFFSET (see [`PositionMode`]).
    pub positions: PositionMode,
    /// More complete frame lines than `Frames:` declares: all are read (`Warn`, the
    /// default) or it is an error.
    pub extra_frames: Policy,
    /// Fewer frame lines than declared (a truncated file): an error (the default), or
    /// the frames that are there are read.
    pub missing_frames: Policy,
    /// Two joints with one name: an error (the default), or the later one is renamed.
    pub duplicate_names: Policy,
}

impl Default for ReadOptions {
    fn default() -> Self {
        ReadOptions {
            positions: PositionMode::Replace,
            extra_frames: Policy::Warn,
            missing_frames: Policy::Error,
            duplicate_names: Policy::Error,
        }
    }
}

impl ReadOptions {
    /// Every doubtful input is an error.
    pub fn strict() -> Self {
        ReadOptions {
            extra_frames: Policy::Error,
            ..Self::default()
        }
    }

    /// Read whatever can be read, with warnings.
    pub fn lenient() -> Self {
        ReadOptions {
            extra_frames: Policy::Warn,
            missing_frames: Policy::Warn,
            duplicate_names: Policy::Warn,
            ..Self::default()
        }
    }
}

/// Something about a file worth knowing that did not stop the reading.
#[derive(Clone, Debug, PartialEq)]
pub struct Warning {
    /// The line it concerns, when it concerns one.
    pub line: Option<usize>,
    pub kind: WarningKind,
}

#[derive(Clone, Debug, PartialEq)]
pub enum WarningKind {
    /// More frame lines than `Frames:` declares; all were read.
    ExtraFrames { declared: usize, read: usize },
    /// Fewer frame lines than declared; those there were read (lenient option).
    MissingFrames { declared: usize, read: usize },
    /// A duplicate joint name, renamed (lenient option).
    RenamedDuplicate {
        name: String,
        renamed: String,
        first_line: usize,
    },
    /// A joint with position channels and a non-zero OFFSET on the same axes: its
    /// position depends on the reading of position channels (replace or add).
    AmbiguousPositions { joint: String },
    /// Joints at the very place of their parent (OFFSET 0 0 0): zero-length bones.
    ZeroLengthBones { joints: Vec<String> },
    /// The file ends after the hierarchy: a skeleton with no frames.
    NoMotion,
    /// The last frame line is cut short (the file was truncated in the middle of it):
    /// dropped, the frames before it read (lenient option).
    CutFrameLine { values: usize, channels: usize },
}

impl fmt::Display for Warning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(l) = self.line {
            write!(f, "line {l}: ")?;
        }
        match &self.kind {
            WarningKind::ExtraFrames { declared, read } => write!(
                f,
                "Frames: declares {declared} frames, the file has {read} frame lines; all {read} were read"
            ),
            WarningKind::MissingFrames { declared, read } => write!(
                f,
                "Frames: declares {declared} frames, the file ends after {read}; those {read} were read"
            ),
            WarningKind::RenamedDuplicate {
                name,
                renamed,
                first_line,
            } => write!(
                f,
                "joint name '{name}' was already used on line {first_line}; renamed '{renamed}'"
            ),
            WarningKind::AmbiguousPositions { joint } => write!(
                f,
                "joint '{joint}' has position channels and a non-zero OFFSET on their axes: \
                 read as the channels replacing the OFFSET; the 'add' reading (OFFSET + channels) \
                 gives another motion"
            ),
            WarningKind::ZeroLengthBones { joints } => write!(
                f,
                "{} zero-length bone(s) (OFFSET 0 0 0): {}",
                joints.len(),
                joints.join(", ")
            ),
            WarningKind::NoMotion => write!(f, "no MOTION section: a skeleton with no frames"),
            WarningKind::CutFrameLine { values, channels } => write!(
                f,
                "the last frame line is cut short ({values} of {channels} values): dropped, the frames before it were read"
            ),
        }
    }
}
