"""osteon: skeleton-based character animation.

A Rust core with numpy arrays in and out: read and write BVH motion capture, forward
kinematics for every frame in one call, slerp sampling, resampling; glTF and OBJ
meshes, skin weights, linear blend and dual quaternion skinning (osteon.skin),
automatic rigging (osteon.rig), and the browser viewer (osteon.view).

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
    cli_main,
    example,
    parse_bvh,
    pose_distance,
    read_bvh,
    read_gltf,
    read_obj,
    read_obj_sequence,
    read_pc2,
    read_sequence,
    write_gltf,
    write_pc2,
)
from . import dataset, deform, ik, motion, rig, skin, volumes


def view(
    *files,
    screenshot=None,
    time: float = 0.0,
    size=(1280, 720),
    method: str = "lbs",
    port: int = 0,
    open_browser: bool = True,
) -> None:
    """Show BVH, glTF/GLB or OBJ files in the osteon viewer, in the browser.

    Without ``screenshot``: serves on 127.0.0.1 (a free port unless ``port``),
    prints the URL, opens the default browser when there is a display and
    ``open_browser``, and serves until Ctrl-C (which then raises
    ``KeyboardInterrupt``, as usual). A BVH gets a body generated around its
    skeleton and rigged by bone heat.

    With ``screenshot="out.png"``: renders the frame at ``time`` seconds, of
    ``size`` (width, height) pixels, with headless Chromium into that PNG, and
    returns. ``method`` is the skinning shown: ``"lbs"``, ``"dqs"`` or
    ``"side"`` (both side by side).

    Raises ``RuntimeError`` when the command fails (its messages are on stderr).
    """
    import os

    args = ["osteon", "view", *(os.fspath(f) for f in files)]
    args += ["--method", method, "--port", str(int(port))]
    if not open_browser:
        args.append("--no-open")
    if screenshot is not None:
        w, h = size
        args += ["--screenshot", os.fspath(screenshot), "--time", repr(float(time))]
        args += ["--size", f"{int(w)}x{int(h)}"]
    code = cli_main(args)
    if code != 0:
        raise RuntimeError(f"osteon view failed (exit code {code}; see its messages)")

__all__ = [
    "Clip",
    "Gltf",
    "GltfSkin",
    "Mesh",
    "SkinWeights",
    "read_gltf",
    "read_obj",
    "ik",
    "motion",
    "rig",
    "skin",
    "volumes",
    "ParseError",
    "Pose",
    "Skeleton",
    "__version__",
    "example",
    "parse_bvh",
    "pose_distance",
    "read_bvh",
    "view",
    "write_gltf",
]
