"""Bounding volumes per bone: a capsule and an oriented box in each joint's frame,
holding every vertex the joint carries; ray picking and contacts in any pose.

    g = osteon.read_gltf("fox.glb")
    clip = g.skin.clip("Run")
    palettes = [g.skin.palette(clip.frame(f)) for f in range(clip.num_frames)]
    v = osteon.volumes.fit(g.mesh, g.weights, g.skin, palettes=palettes)   # hold these frames
    joints, t = v.raycast(palettes[0], origins, directions)                # (N,) -1 where missed
    v.contacts(palette)        # [(joint a, joint b, depth)]: parts apart at rest that overlap
    v.below_floor(palette)     # [(joint, depth)]: parts reaching below y = 0
    v.capsules, v.boxes, v.hull_volumes                                    # per joint, own frame
"""

from ._osteon import volumes as _volumes

Volumes = _volumes.Volumes
fit = _volumes.fit

__all__ = ["Volumes", "fit"]
