"""Type stubs for the compiled module (crates/osteon-py)."""

from os import PathLike
from typing import Any, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

class ParseError(ValueError):
    """A file could not be read; where and why."""

    file: Optional[str]
    line: int
    column: int
    message: str

class Skeleton:
    """Joints in depth-first order, each parent before its children."""

    def __init__(
        self,
        names: Sequence[str],
        parents: Sequence[int],
        offsets: npt.ArrayLike,
        channels: Optional[Sequence[str]] = None,
        end_sites: Optional[Sequence[bool]] = None,
    ) -> None: ...
    def __len__(self) -> int: ...
    @property
    def names(self) -> List[str]: ...
    @property
    def parents(self) -> npt.NDArray[np.int32]:
        """(J,) parent indices, -1 for roots."""
    @property
    def offsets(self) -> npt.NDArray[np.float32]:
        """(J, 3) rest translations relative to the parent."""
    @property
    def end_sites(self) -> List[bool]: ...
    @property
    def channels(self) -> List[List[str]]: ...
    @property
    def bones(self) -> List[Tuple[int, int]]: ...
    def find(self, name: str) -> Optional[int]: ...
    def children(self, joint: int) -> List[int]: ...
    def depth(self, joint: int) -> int: ...
    def chain(self, a: int, b: int) -> Optional[List[int]]: ...
    def rest_pose(self) -> "Pose": ...
    def inverse_bind(self) -> npt.NDArray[np.float32]:
        """(J, 4, 4) inverse model matrices of the rest pose."""
    def palette(self, pose: "Pose", inverse_bind: Optional[npt.ArrayLike] = None) -> npt.NDArray[np.float32]:
        """(J, 4, 4) model_j @ inverse_bind_j (bound at the rest pose by default)."""
    def dof(self, joint: int) -> Tuple[int, int]:
        """(rotation, translation) degrees of freedom."""

class Pose:
    def __init__(
        self,
        skeleton: Skeleton,
        rotations: Optional[npt.ArrayLike] = None,
        translations: Optional[npt.ArrayLike] = None,
    ) -> None: ...
    @staticmethod
    def rest(skeleton: Skeleton) -> "Pose": ...
    """One pose: local rotations and translations of every joint."""

    @property
    def skeleton(self) -> Skeleton: ...
    @property
    def rotations(self) -> npt.NDArray[np.float32]:
        """(J, 4) quaternions (x, y, z, w); a copy."""
    @property
    def translations(self) -> npt.NDArray[np.float32]:
        """(J, 3); a copy."""
    def world_matrices(self) -> npt.NDArray[np.float32]:
        """(J, 4, 4) model-space matrices, m[j] @ [x, y, z, 1]."""
    def world_positions(self, dtype: Any = None) -> npt.NDArray[Any]:
        """(J, 3) model-space joint positions."""

class Clip:
    """Frames of a skeleton's motion; immutable."""

    @staticmethod
    def from_arrays(
        skeleton: Skeleton, frame_time: float, rotations: npt.ArrayLike, translations: npt.ArrayLike
    ) -> "Clip": ...
    def __len__(self) -> int: ...
    @property
    def skeleton(self) -> Skeleton: ...
    @property
    def frame_time(self) -> float: ...
    @property
    def fps(self) -> float: ...
    @property
    def num_frames(self) -> int: ...
    @property
    def num_joints(self) -> int: ...
    @property
    def duration(self) -> float: ...
    @property
    def warnings(self) -> List[str]: ...
    @property
    def rotations(self) -> npt.NDArray[np.float32]:
        """(F, J, 4) local quaternions (x, y, z, w); a copy."""
    @property
    def translations(self) -> npt.NDArray[np.float32]:
        """(F, J, 3) local translations; a copy."""
    @property
    def channel_values(self) -> npt.NDArray[np.float32]:
        """(F, C) BVH channel values, degrees and file units."""
    def world_positions(self, dtype: Any = None) -> npt.NDArray[Any]:
        """(F, J, 3) model-space joint positions for all frames, in one call."""
    def world_matrices(self) -> npt.NDArray[np.float32]:
        """(F, J, 4, 4) model-space matrices for all frames."""
    def world_positions_at(self, times: Sequence[float], loop: bool = False, dtype: Any = None) -> npt.NDArray[Any]:
        """(T, J, 3) positions at arbitrary times, by slerp between frames."""
    def frame(self, i: int) -> Pose: ...
    def sample(self, t: float, loop: bool = False) -> Pose: ...
    def resample(self, fps: float) -> "Clip": ...
    def trim(self, start: float, end: float) -> "Clip": ...
    def scaled(self, s: float) -> "Clip": ...
    def write_bvh(self, path: Union[str, PathLike]) -> None: ...
    def to_bvh(self) -> str: ...

class Mesh:
    """A triangle mesh."""

    def __init__(self, positions: npt.ArrayLike, faces: npt.ArrayLike, normals: Optional[npt.ArrayLike] = None) -> None: ...
    @property
    def positions(self) -> npt.NDArray[np.float32]:
        """(V, 3); a copy."""
    @property
    def normals(self) -> npt.NDArray[np.float32]:
        """(V, 3) unit normals; a copy."""
    @property
    def uvs(self) -> Optional[npt.NDArray[np.float32]]: ...
    @property
    def faces(self) -> npt.NDArray[np.uint32]:
        """(T, 3) vertex indices."""
    def write_obj(self, path: Union[str, PathLike]) -> None: ...

class SkinWeights:
    """K influences per vertex, sorted, summing to 1."""

    def __init__(self, joints: npt.ArrayLike, weights: npt.ArrayLike) -> None: ...
    @property
    def joints(self) -> npt.NDArray[np.int32]: ...
    @property
    def weights(self) -> npt.NDArray[np.float32]: ...

class GltfSkin:
    """A glTF skin: skeleton, inverse bind matrices, clips."""

    @property
    def name(self) -> str: ...
    @property
    def skeleton(self) -> Skeleton: ...
    @property
    def inverse_bind(self) -> npt.NDArray[np.float32]: ...
    @property
    def root_transform(self) -> npt.NDArray[np.float32]: ...
    @property
    def clips(self) -> List[Tuple[str, Clip]]: ...
    def clip(self, key: Union[str, int]) -> Clip: ...
    def palette(self, pose: Pose) -> npt.NDArray[np.float32]:
        """(J, 4, 4) skinning matrices of a pose."""

class Gltf:
    """A glTF file's skins and meshes."""

    @property
    def skins(self) -> List[GltfSkin]: ...
    @property
    def meshes(self) -> List[Tuple[str, Mesh, Optional[int], Optional[SkinWeights]]]: ...
    @property
    def mesh(self) -> Optional[Mesh]: ...
    @property
    def weights(self) -> Optional[SkinWeights]: ...
    @property
    def skin(self) -> Optional[GltfSkin]: ...
    @property
    def warnings(self) -> List[str]: ...
    def morph_targets(self, mesh: int = 0) -> Tuple[npt.NDArray[np.float32], Optional[npt.NDArray[np.float32]]]: ...
    def morph_weights(
        self, mesh: int = 0, animation: Optional[str] = None, time: float = 0.0
    ) -> npt.NDArray[np.float32]: ...
    def scene_mesh(self, animation: Optional[str] = None, time: float = 0.0, method: str = "lbs") -> Mesh: ...

def read_gltf(path: Union[str, PathLike]) -> Gltf: ...
def read_obj(path: Union[str, PathLike]) -> Mesh: ...
def read_obj_sequence(paths: Sequence[Union[str, PathLike]]) -> Tuple[Mesh, npt.NDArray[np.float32]]: ...
def read_pc2(path: Union[str, PathLike]) -> Tuple[npt.NDArray[np.float32], float, float]: ...
def read_sequence(
    path: Union[str, PathLike], animation: Optional[str] = None, fps: Optional[float] = None
) -> Tuple[Optional[Mesh], npt.NDArray[np.float32], Optional[float]]: ...
def write_pc2(
    path: Union[str, PathLike], positions: npt.ArrayLike, start: float = 0.0, rate: float = 1.0
) -> None: ...
def write_gltf(
    path: Union[str, PathLike],
    skeleton: Skeleton,
    clips: Any = None,
    mesh: Optional[Mesh] = None,
    weights: Optional[SkinWeights] = None,
    inverse_bind: Optional[npt.ArrayLike] = None,
) -> None: ...
def read_bvh(
    path: Union[str, PathLike], *, positions: str = "replace", strict: bool = False, lenient: bool = False
) -> Clip: ...
def parse_bvh(
    text: Union[str, bytes], *, positions: str = "replace", strict: bool = False, lenient: bool = False
) -> Clip: ...
def example(name: str) -> Clip: ...
def pose_distance(a: Pose, b: Pose) -> float: ...
def cli_main(argv: List[str]) -> int: ...
