"""Deformers besides skinning: free-form deformation (Sederberg and Parry 1986).

    lattice = osteon.deform.Lattice.around(points, (2, 6, 2))   # or Lattice(box_min, box_max, divisions)
    control = lattice.rest_control                            # (3, 7, 3, 3): gives every point back
    control[1, 3, 1] += (0.2, 0, 0)                           # move a control point
    moved = lattice.deform(points, control)                   # (N, 3)
    moved = osteon.deform.ffd(points, box_min, box_max, control)

`osteon skin CHAR.glb --ffd 2x6x2` skins a character through a lattice whose control
points are skinned to its skeleton.

Blend shapes (morph targets), before skinning as glTF orders them:

    g = osteon.read_gltf("face.glb")
    deltas, normal_deltas = g.morph_targets(0)                # (T, V, 3) each
    face = osteon.deform.morph(g.meshes[0][1], g.morph_weights(0) * 0 + 0.5, deltas, normal_deltas)

Back from a mesh sequence to a rig (smooth skinning decomposition with rigid bones):

    mesh, frames, fps = osteon.read_sequence("walk.pc2")      # or a folder of OBJ, or a .glb animation
    weights, transforms, centres, rms = osteon.deform.fit_rig(rest_points, frames, bones=24)
    # frames[t, i] ~ sum_j w_ij transforms[t, j] @ rest[i]; `osteon fit-rig` writes it as glTF

Dynamic wrinkles (Larboulette and Cani 2004) on a skinned mesh, along a curve of vertices:

    moved, amplitude = osteon.deform.wrinkle(rest, skinned, normals, path, radius=0.05, waves=3)

Soft tissue: muscles that keep their volume, skin on springs:

    m = osteon.deform.Muscles.humanoid(g.skin.skeleton, mesh, weights, skin=g.skin)
    lifted = m.apply(palette, skinned, skinned_normals)       # (V, 3), the skin over swelling muscles
    open("muscles.json", "w").write(m.to_json())              # edit, then Muscles.from_json(text, skeleton, mesh)
    tail = osteon.deform.jiggle_strength(weights, {13: 1.0, 14: 1.0, 15: 1.0})
    springs = osteon.deform.Jiggle(tail, frequency=3.0, damping=0.25)
    shown = springs.step(skinned, 1 / 30)                     # each frame, in order
"""

from ._osteon import deform as _deform

Lattice = _deform.Lattice
ffd = _deform.ffd
morph = _deform.morph
fit_rig = _deform.fit_rig
wrinkle = _deform.wrinkle
Muscles = _deform.Muscles
Jiggle = _deform.Jiggle
jiggle_strength = _deform.jiggle_strength
