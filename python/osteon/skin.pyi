from typing import Tuple, Union

import numpy as np
import numpy.typing as npt

from ._osteon import Mesh, SkinWeights

def lbs(mesh: Mesh, weights: SkinWeights, palette: npt.ArrayLike, normals: bool = False) -> Union[npt.NDArray[np.float32], Tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]]:
    """Linear blend skinning: (V, 3) positions, or (positions, normals)."""

def dqs(mesh: Mesh, weights: SkinWeights, palette: npt.ArrayLike, normals: bool = False) -> Union[npt.NDArray[np.float32], Tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]]:
    """Dual quaternion skinning: (V, 3) positions, or (positions, normals)."""
