from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np
import numpy.typing as npt

from ._osteon import Clip

class Graph:
    @staticmethod
    def build(
        clips: Sequence[Clip],
        fps: Optional[float] = 30.0,
        window: int = 10,
        threshold: Optional[float] = None,
        distance: str = "windowed",
    ) -> "Graph": ...
    @property
    def transitions(self) -> npt.NDArray[np.int64]: ...
    @property
    def threshold(self) -> float: ...
    @property
    def window(self) -> int: ...
    @property
    def frame_time(self) -> float: ...
    def walk(self, seconds: float, seed: int = 0, plant_feet: bool = False) -> Tuple[Clip, Dict[str, Any]]: ...
    def follow(
        self, path: npt.ArrayLike, max_seconds: float = 600.0, plant_feet: bool = False
    ) -> Tuple[Clip, Dict[str, Any]]: ...

class MatchingDatabase:
    def __init__(
        self,
        clips: Sequence[Clip],
        fps: Optional[float] = 60.0,
        horizons: Tuple[int, int, int] = (20, 40, 60),
        weights: Tuple[float, float, float, float, float] = (0.75, 1.0, 1.0, 1.0, 1.5),
        margin: int = 20,
        mirror: bool = False,
    ) -> None: ...
    def __len__(self) -> int: ...
    @property
    def features(self) -> npt.NDArray[np.float32]: ...
    @property
    def mean(self) -> npt.NDArray[np.float32]: ...
    @property
    def scale(self) -> npt.NDArray[np.float32]: ...
    @property
    def frame_time(self) -> float: ...
    @property
    def clips(self) -> List[Clip]: ...
    def frame(self, i: int) -> Tuple[int, int]: ...
    def query(
        self, features: npt.ArrayLike, k: int = 1
    ) -> Tuple[npt.NDArray[np.int64], npt.NDArray[np.float32]]: ...
    def steer(
        self,
        velocities: npt.ArrayLike,
        facings: Optional[npt.ArrayLike] = None,
        halflife: float = 0.1,
    ) -> Tuple[Clip, npt.NDArray[np.int64]]: ...

def distance_matrix(
    clips: Sequence[Clip],
    window: int = 10,
    client: Any = None,
    block: int = 1024,
    distance: str = "windowed",
) -> npt.NDArray[np.float32]: ...
