from typing import Optional, Sequence, Tuple

import numpy as np
import numpy.typing as npt

from ._osteon import Mesh, SkinWeights

class Lattice:
    def __init__(self, box_min: npt.ArrayLike, box_max: npt.ArrayLike, divisions: Tuple[int, int, int]) -> None: ...
    @staticmethod
    def around(points: npt.ArrayLike, divisions: Tuple[int, int, int], margin: float = 0.05) -> "Lattice": ...
    @property
    def box_min(self) -> npt.NDArray[np.float32]: ...
    @property
    def box_max(self) -> npt.NDArray[np.float32]: ...
    @property
    def divisions(self) -> Tuple[int, int, int]: ...
    @property
    def rest_control(self) -> npt.NDArray[np.float32]: ...
    def deform(self, points: npt.ArrayLike, control: npt.ArrayLike) -> npt.NDArray[np.float32]: ...

def ffd(
    points: npt.ArrayLike, box_min: npt.ArrayLike, box_max: npt.ArrayLike, control: npt.ArrayLike
) -> npt.NDArray[np.float32]: ...
def morph(
    mesh: "Mesh", weights: npt.ArrayLike, positions: npt.ArrayLike, normals: Optional[npt.ArrayLike] = None
) -> "Mesh": ...
def fit_rig(
    rest: npt.ArrayLike, frames: npt.ArrayLike, bones: int, influences: int = 4, iterations: int = 30
) -> Tuple["SkinWeights", npt.NDArray[np.float32], npt.NDArray[np.float32], float]: ...
def wrinkle(
    rest: npt.ArrayLike,
    positions: npt.ArrayLike,
    normals: npt.ArrayLike,
    path: Sequence[int],
    radius: float,
    waves: int = 3,
) -> Tuple[npt.NDArray[np.float32], float]: ...
