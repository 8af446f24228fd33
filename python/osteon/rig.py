"""Automatic rigging: a body for a bare skeleton, and skin weights by bone heat or by
distance to the bones.

    clip = osteon.example("walker")
    body = osteon.rig.body(clip.skeleton)                       # a closed Mesh
    weights, report = osteon.rig.heat_weights(body, clip.skeleton)
"""

from ._osteon import rig as _rig

body = _rig.body
heat_weights = _rig.heat_weights
distance_weights = _rig.distance_weights

__all__ = ["body", "heat_weights", "distance_weights"]
