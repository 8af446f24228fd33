from typing import Any, Dict, Optional, Sequence, Tuple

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
    ) -> "Graph": ...
    @property
    def transitions(self) -> npt.NDArray[np.int64]: ...
    @property
    def threshold(self) -> float: ...
    @property
    def window(self) -> int: ...
    @property
    def frame_time(self) -> float: ...
    def walk(self, seconds: float, seed: int = 0) -> Tuple[Clip, Dict[str, Any]]: ...

def distance_matrix(clips: Sequence[Clip], window: int = 10) -> npt.NDArray[np.float32]: ...
