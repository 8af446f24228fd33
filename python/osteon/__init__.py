"""osteon: skeleton-based character animation.

A Rust core with numpy arrays in and out: read and write BVH motion capture, forward
kinematics for every frame in one call, slerp sampling, resampling; glTF and OBJ
meshes, skin weights, linear blend and dual quaternion skinning (osteon.skin).

    >>> import osteon
    >>> clip = osteon.example("walker")
    >>> clip.world_positions().shape   # (frames, joints, 3)
    (133, 26, 3)

Arrays are float32 and C-contiguous unless asked otherwise, and every array returned
is a copy: changing it never changes the clip. Quaternions are (x, y, z, w).
"""

from ._osteon import (
    Clip,
    Gltf,
    GltfSkin,
    Mesh,
    ParseError,
    Pose,
    Skeleton,
    SkinWeights,
    __version__,
    example,
    parse_bvh,
    pose_distance,
    read_bvh,
    read_gltf,
    read_obj,
)
from . import rig, skin

__all__ = [
    "Clip",
    "Gltf",
    "GltfSkin",
    "Mesh",
    "SkinWeights",
    "read_gltf",
    "read_obj",
    "rig",
    "skin",
    "ParseError",
    "Pose",
    "Skeleton",
    "__version__",
    "example",
    "parse_bvh",
    "pose_distance",
    "read_bvh",
]
