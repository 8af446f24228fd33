from typing import Any, Dict, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

from ._osteon import Clip, Pose, Skeleton

Joint = Union[str, int]

def solve(
    skeleton: Skeleton,
    pose: Pose,
    targets: Mapping[Joint, Sequence[float]],
    method: str = "fabrik",
    limits: Union[None, str, Clip] = None,
    iterations: int = 100,
    tolerance: float = 1e-4,
    roots: Optional[Mapping[Joint, Joint]] = None,
    orientations: Optional[Mapping[Joint, Sequence[float]]] = None,
    translate_root: bool = False,
) -> Tuple[Pose, Dict[str, Dict[str, Any]]]:
    """Targets together (fabrik, dls) or chain by chain; info: error, iterations, converged by joint."""

def solve_chains(
    skeleton: Skeleton,
    pose: Pose,
    root: Joint,
    tip: Joint,
    targets: npt.ArrayLike,
    method: str = "fabrik",
    limits: Union[None, str, Clip] = None,
    iterations: int = 100,
    tolerance: float = 1e-4,
) -> Tuple[npt.NDArray[np.float32], npt.NDArray[np.float32], npt.NDArray[np.int64]]:
    """(N, J, 4) rotations, (N,) errors, (N,) iterations: one solve a target, on all cores."""

def footlock(clip: Clip, joints: Optional[Sequence[Joint]] = None) -> Tuple[Clip, list]:
    """Feet pinned where they landed during each contact; report: one dict a contact."""
