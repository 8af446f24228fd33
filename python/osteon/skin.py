"""Skinning: mesh vertices deformed by a palette of joint matrices.

    g = osteon.read_gltf("fox.glb")
    pose = g.skin.clip("Walk").sample(0.3)
    v = osteon.skin.lbs(g.mesh, g.weights, g.skin.palette(pose))        # (V, 3)
    v, n = osteon.skin.dqs(g.mesh, g.weights, g.skin.palette(pose), normals=True)
"""

from ._osteon import skin as _skin

lbs = _skin.lbs
dqs = _skin.dqs

__all__ = ["lbs", "dqs"]
