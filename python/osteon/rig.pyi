from typing import Any, Dict, Optional, Tuple

import numpy.typing as npt

from ._osteon import Clip, Mesh, Skeleton, SkinWeights

def body(skeleton: Skeleton, resolution: int = 96, thickness: float = 1.0) -> Mesh:
    """A closed body mesh around the skeleton's rest pose."""

def heat_weights(mesh: Mesh, skeleton: Skeleton, influences: int = 4, joint_positions: Optional[npt.ArrayLike] = None) -> Tuple[SkinWeights, Dict[str, Any]]:
    """Bone heat weights and a report of what was repaired."""

def distance_weights(mesh: Mesh, skeleton: Skeleton, influences: int = 4, power: float = 4.0, joint_positions: Optional[npt.ArrayLike] = None) -> SkinWeights:
    """Weights by inverse distance to the bones."""

def skeleton_of(mesh: Mesh, up: Optional[npt.ArrayLike] = None, front: Optional[npt.ArrayLike] = None, plain: bool = False) -> Tuple[Skeleton, Dict[str, Any]]:
    """The skeleton of a bare mesh: the humanoid template when it fits, else its curve skeleton."""

def retarget(clip: Clip, skeleton: Skeleton) -> Clip:
    """The clip carried onto another skeleton by joint names and roles."""
