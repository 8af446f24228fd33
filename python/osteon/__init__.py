"""osteon: skeleton-based character animation.

A Rust core with numpy arrays in and out: read and write BVH motion capture, forward
kinematics for every frame in one call, slerp sampling, resampling.

    >>> import osteon
    >>> clip = osteon.example("walker")
    >>> clip.world_positions().shape   # (frames, joints, 3)
    (133, 26, 3)

Arrays are float32 and C-contiguous unless asked otherwise, and every array returned
is a copy: changing it never changes the clip. Quaternions are (x, y, z, w).
"""

from ._osteon import (
    Clip,
    ParseError,
    Pose,
    Skeleton,
    __version__,
    example,
    parse_bvh,
    pose_distance,
    read_bvh,
)

__all__ = [
    "Clip",
    "ParseError",
    "Pose",
    "Skeleton",
    "__version__",
    "example",
    "parse_bvh",
    "pose_distance",
    "read_bvh",
]
