from typing import Optional, Tuple, Union

import numpy as np
import numpy.typing as npt

from ._osteon import Mesh, SkinWeights

def lbs(mesh: Mesh, weights: SkinWeights, palette: npt.ArrayLike, normals: bool = False) -> Union[npt.NDArray[np.float32], Tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]]:
    """Linear blend skinning: (V, 3) positions, or (positions, normals)."""

def dqs(mesh: Mesh, weights: SkinWeights, palette: npt.ArrayLike, normals: bool = False) -> Union[npt.NDArray[np.float32], Tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]]:
    """Dual quaternion skinning: (V, 3) positions, or (positions, normals)."""

def cor(mesh: Mesh, weights: SkinWeights, palette: npt.ArrayLike, normals: bool = False, centers: Optional[npt.ArrayLike] = None) -> Union[npt.NDArray[np.float32], Tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]]:
    """Skinning about optimized centres of rotation: (V, 3) positions, or (positions, normals)."""

def centers_of_rotation(mesh: Mesh, weights: SkinWeights, sigma: float = 0.1, max_edge: Optional[float] = None) -> npt.NDArray[np.float32]:
    """Each vertex's optimized centre of rotation, (V, 3)."""

def delta_mush(mesh: Mesh, weights: SkinWeights, palette: npt.ArrayLike, normals: bool = False) -> Union[npt.NDArray[np.float32], Tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]]:
    """LBS corrected by Delta Mush: (V, 3) positions, or (positions, normals)."""

def direct_delta_mush(mesh: Mesh, weights: SkinWeights, palette: npt.ArrayLike, normals: bool = False) -> Union[npt.NDArray[np.float32], Tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]]:
    """Direct Delta Mush (smoothing folded into per-vertex matrices): (V, 3) positions, or (positions, normals)."""

class DirectDeltaMush:
    """Direct delta mush's per-vertex matrices, computed once; apply() skins by them."""
    def __init__(self, mesh: Mesh, weights: SkinWeights) -> None: ...
    def apply(self, palette: npt.ArrayLike, normals: bool = False) -> Union[npt.NDArray[np.float32], Tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]]: ...
