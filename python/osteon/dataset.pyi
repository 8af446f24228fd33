from typing import Any, Callable, Dict, Iterator, List, Optional, Sequence, Tuple, Union
import os

import numpy as np
import numpy.typing as npt

_Inputs = Union[str, os.PathLike, Sequence[Union[str, os.PathLike]]]

class Planner:
    def __init__(self, out: Union[str, os.PathLike], options: str) -> None: ...
    def known(self) -> List[str]: ...
    def add(self, result: bytes) -> None: ...
    def write_tasks(self, chunks_per_task: int) -> List[str]: ...
    def chunks(self) -> int: ...
    def set_moments(self, task: str, moments: str) -> None: ...
    def finish(self) -> Dict[str, int]: ...

def options(
    features: Optional[Union[str, Sequence[str]]] = None,
    fps: Optional[float] = None,
    scale: Optional[float] = None,
    units: Optional[str] = None,
    window: Optional[int] = None,
    stride: Optional[int] = None,
    chunk_frames: int = 4096,
    positions: str = "replace",
    lenient: bool = False,
) -> str: ...
def files(inputs: _Inputs) -> List[str]: ...
def build(
    inputs: _Inputs,
    out: Union[str, os.PathLike],
    *,
    features: Optional[Union[str, Sequence[str]]] = None,
    fps: Optional[float] = None,
    scale: Optional[float] = None,
    units: Optional[str] = None,
    window: Optional[int] = None,
    stride: Optional[int] = None,
    chunk_frames: int = 4096,
    positions: str = "replace",
    lenient: bool = False,
    client: Any = None,
    chunks_per_task: Optional[int] = None,
    progress: Optional[Callable[[int, int, int, int], None]] = None,
) -> Dict[str, int]: ...

class Group:
    id: str
    joints: List[str]
    parents: npt.NDArray[np.int32]
    files: List[str]
    animations: List[Optional[str]]
    fps: npt.NDArray[np.float64]
    rest_offsets: npt.NDArray[np.float32]
    offsets: npt.NDArray[np.int64]
    @property
    def features(self) -> List[str]: ...
    def __len__(self) -> int: ...
    def __getitem__(self, name: str) -> Any: ...
    def clip(self, c: int, feature: str) -> np.ndarray: ...
    def stats(self, feature: str) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
    @property
    def windows(self) -> Optional[npt.NDArray[np.int64]]: ...
    @property
    def window(self) -> Optional[int]: ...

class Dataset:
    path: str
    options: Dict[str, Any]
    group_ids: List[str]
    groups: Dict[str, Group]
    def __init__(self, path: Union[str, os.PathLike]) -> None: ...
    @property
    def manifest(self) -> Any: ...
    def batches(
        self,
        batch_size: int = 32,
        group: Optional[str] = None,
        features: Optional[Sequence[str]] = None,
        seed: int = 0,
        shuffle: bool = True,
        normalize: bool = False,
        drop_last: bool = False,
    ) -> Iterator[Dict[str, np.ndarray]]: ...
    def torch_dataset(
        self, group: Optional[str] = None, features: Optional[Sequence[str]] = None, normalize: bool = False
    ) -> Any: ...

def open(path: Union[str, os.PathLike]) -> Dataset: ...
