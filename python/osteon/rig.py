"""Automatic rigging: a body for a bare skeleton, skin weights by bone heat or by
distance to the bones, and a skeleton for a bare mesh.

    clip = osteon.example("walker")
    body = osteon.rig.body(clip.skeleton)                       # a closed Mesh
    weights, report = osteon.rig.heat_weights(body, clip.skeleton)
    found, report = osteon.rig.skeleton_of(body)                # Hips ... LeftToeBase
    walk = osteon.rig.retarget(clip, found)                     # by joint names
"""

from ._osteon import rig as _rig

body = _rig.body
heat_weights = _rig.heat_weights
distance_weights = _rig.distance_weights
skeleton_of = _rig.skeleton_of
retarget = _rig.retarget

__all__ = ["body", "heat_weights", "distance_weights", "skeleton_of", "retarget"]
