"""Skinning: mesh vertices deformed by a palette of joint matrices.

    g = osteon.read_gltf("fox.glb")
    pose = g.skin.clip("Walk").sample(0.3)
    v = osteon.skin.lbs(g.mesh, g.weights, g.skin.palette(pose))        # (V, 3)
    v, n = osteon.skin.dqs(g.mesh, g.weights, g.skin.palette(pose), normals=True)
    c = osteon.skin.centers_of_rotation(g.mesh, g.weights)               # once
    v = osteon.skin.cor(g.mesh, g.weights, g.skin.palette(pose), centers=c)
    v = osteon.skin.delta_mush(g.mesh, g.weights, g.skin.palette(pose))
    v = osteon.skin.direct_delta_mush(g.mesh, g.weights, g.skin.palette(pose))
    ddm = osteon.skin.DirectDeltaMush(g.mesh, g.weights)                 # once
    v = ddm.apply(g.skin.palette(pose))
"""

from ._osteon import skin as _skin

lbs = _skin.lbs
dqs = _skin.dqs
cor = _skin.cor
centers_of_rotation = _skin.centers_of_rotation
delta_mush = _skin.delta_mush
direct_delta_mush = _skin.direct_delta_mush
DirectDeltaMush = _skin.DirectDeltaMush

__all__ = ["lbs", "dqs", "cor", "centers_of_rotation", "delta_mush", "direct_delta_mush", "DirectDeltaMush"]
