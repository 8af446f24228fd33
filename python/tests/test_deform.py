"""osteon.deform: free-form deformation against a numpy Bernstein sum."""

from math import comb

import numpy as np
import pytest

import osteon


def bernstein_sum(points, lo, hi, control):
    """sum_ijk B_i(s) B_j(t) B_k(u) P_ijk by the book, in float64."""
    s = (points.astype(np.float64) - lo) / (hi - lo)
    l, m, n = (d - 1 for d in control.shape[:3])

    def basis(d, x):
        return np.stack([comb(d, i) * x**i * (1 - x) ** (d - i) for i in range(d + 1)], -1)

    bx, by, bz = basis(l, s[:, 0]), basis(m, s[:, 1]), basis(n, s[:, 2])
    return np.einsum("pi,pj,pk,ijkc->pc", bx, by, bz, control.astype(np.float64))


def test_rest_lattice_and_a_random_one():
    rng = np.random.default_rng(3)
    lo, hi = np.array([-1.0, 0.0, -0.5], np.float32), np.array([1.0, 2.0, 0.5], np.float32)
    pts = (lo + (hi - lo) * rng.random((300, 3))).astype(np.float32)
    lat = osteon.deform.Lattice(lo, hi, (2, 3, 4))
    rest = lat.rest_control
    assert rest.shape == (3, 4, 5, 3) and lat.divisions == (2, 3, 4)
    np.testing.assert_allclose(lat.deform(pts, rest), pts, atol=1e-5)
    control = (rest + rng.normal(0, 0.1, rest.shape)).astype(np.float32)
    want = bernstein_sum(pts, lo, hi, control)
    np.testing.assert_allclose(lat.deform(pts, control), want, atol=1e-5)
    np.testing.assert_allclose(osteon.deform.ffd(pts, lo, hi, control), want, atol=1e-5)
    around = osteon.deform.Lattice.around(pts, (1, 1, 1), margin=0.1)
    assert (around.box_min < pts.min(0)).all() and (around.box_max > pts.max(0)).all()


def test_refusals():
    lat = osteon.deform.Lattice(np.zeros(3), np.ones(3), (2, 2, 2))
    pts = np.full((4, 3), 0.5, np.float32)
    with pytest.raises(ValueError, match="shape"):
        lat.deform(pts, np.zeros((2, 2, 2, 3), np.float32))
    with pytest.raises(ValueError, match="points"):
        lat.deform(np.zeros((4, 2), np.float32), lat.rest_control)
    with pytest.raises(TypeError, match="control"):
        lat.deform(pts, "not an array")
    with pytest.raises(ValueError, match="box"):
        osteon.deform.Lattice(np.ones(3), np.zeros(3), (1, 1, 1))
    with pytest.raises(ValueError, match="divisions"):
        osteon.deform.Lattice(np.zeros(3), np.ones(3), (0, 1, 1))


def test_morph_targets_of_a_real_file(data_dir):
    g = osteon.read_gltf(str(data_dir / "mesh" / "SimpleMorph.gltf"))
    mesh = g.meshes[0][1]
    pos, nrm = g.morph_targets(0)
    assert pos.shape == (2, len(mesh.positions), 3)
    assert g.morph_weights(0).shape == (2,)
    w = np.array([0.3, 0.7], np.float32)
    out = osteon.deform.morph(mesh, w, pos, nrm)
    want = mesh.positions.astype(np.float64) + np.einsum("t,tvc->vc", w.astype(np.float64), pos)
    np.testing.assert_allclose(out.positions, want, atol=1e-6)
    np.testing.assert_allclose(np.linalg.norm(out.normals, axis=1), 1.0, atol=1e-5)
    with pytest.raises(ValueError, match="positions"):
        osteon.deform.morph(mesh, w, pos[:, :-1])
    with pytest.raises(ValueError, match="weights"):
        osteon.deform.morph(mesh, np.zeros((2, 2), np.float32), pos)


def test_pc2_as_the_format_says(tmp_path):
    import struct

    rng = np.random.default_rng(1)
    pos = rng.normal(size=(4, 5, 3)).astype(np.float32)
    p = tmp_path / "a.pc2"
    osteon.write_pc2(str(p), pos, start=2.0, rate=0.5)
    b = p.read_bytes()
    # char[12], int32 version, int32 points, float start, float rate, int32 samples.
    magic, version, points, start, rate, samples = struct.unpack("<12siiffi", b[:32])
    assert (magic, version, points, start, rate, samples) == (b"POINTCACHE2\0", 1, 5, 2.0, 0.5, 4)
    np.testing.assert_array_equal(np.frombuffer(b[32:], "<f4").reshape(4, 5, 3), pos)
    # A file made by hand reads back.
    q = tmp_path / "b.pc2"
    q.write_bytes(struct.pack("<12siiffi", b"POINTCACHE2\0", 1, 2, 0.0, 1.0, 1) + struct.pack("<6f", *range(6)))
    got, s, r = osteon.read_pc2(str(q))
    assert got.shape == (1, 2, 3) and (s, r) == (0.0, 1.0)
    np.testing.assert_array_equal(got.ravel(), np.arange(6, dtype=np.float32))
    q.write_bytes(b[:40])
    with pytest.raises(ValueError, match="need"):
        osteon.read_pc2(str(q))


def test_obj_sequence(tmp_path):
    mesh = osteon.rig.body(osteon.example("walker").skeleton, resolution=24)
    paths = []
    for k in range(3):
        p = tmp_path / f"frame_{k:04d}.obj"
        moved = osteon.Mesh(mesh.positions + np.float32(0.1 * k), mesh.faces)
        _write_obj(p, moved)
        paths.append(str(p))
    m, seq = osteon.read_obj_sequence(paths)
    assert seq.shape == (3, len(mesh.positions), 3)
    np.testing.assert_allclose(seq[2] - seq[0], 0.2, atol=1e-5)


def _write_obj(path, mesh):
    with open(path, "w") as f:
        for p in mesh.positions:
            f.write(f"v {float(p[0])!r} {float(p[1])!r} {float(p[2])!r}\n")
        for t in mesh.faces + 1:
            f.write(f"f {t[0]} {t[1]} {t[2]}\n")


def test_fit_rig_finds_known_bones_and_reads_sequences(tmp_path):
    """Three bones move a bar; the fitted rig, rebuilt here in numpy from its weights
    and matrices, gives the frames back."""
    rng = np.random.default_rng(11)
    n, f = 240, 16
    rest = rng.random((n, 3)).astype(np.float32) * np.array([3.0, 0.4, 0.4], np.float32)
    # Bones along x, their neighbours blended over half a unit about x = 1 and x = 2,
    # as a skin blends an elbow.
    x = rest[:, 0]
    ramp = lambda c: np.clip((x - c) / 0.5 + 0.5, 0, 1)  # noqa: E731
    dense = np.stack([1 - ramp(1), ramp(1) - ramp(2), ramp(2)], 1)

    def rot(axis, angle):
        axis = axis / np.linalg.norm(axis)
        k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
        return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k

    mats = np.zeros((f, 3, 4, 4))
    for t in range(f):
        for j in range(3):
            m = np.eye(4)
            m[:3, :3] = rot(rng.normal(size=3), 0.8 * np.sin(0.3 * t + j))
            m[:3, 3] = rng.normal(0, 0.2, 3) + [0, 0.1 * t, 0]
            mats[t, j] = m
    hom = np.c_[rest.astype(np.float64), np.ones(n)]
    frames = np.einsum("ij,tjab,ib->tia", dense, mats, hom)[..., :3].astype(np.float32)
    weights, transforms, centres, rms = osteon.deform.fit_rig(rest, frames, 3)
    assert transforms.shape == (f, 3, 4, 4) and centres.shape == (3, 3)
    j, w = weights.joints, weights.weights
    rebuilt = np.zeros((f, n, 3))
    for k in range(j.shape[1]):
        m = transforms[:, j[:, k]]  # (F, N, 4, 4)
        rebuilt += w[None, :, k, None] * np.einsum("tnab,nb->tna", m, hom)[..., :3]
    err = np.sqrt(((rebuilt - frames) ** 2).sum(-1).mean())
    assert abs(err - rms) < 1e-5
    diag = np.linalg.norm(rest.max(0) - rest.min(0))
    assert err < 0.005 * diag, err / diag
    # Each fitted bone's matrices are rigid.
    r = transforms[..., :3, :3]
    np.testing.assert_allclose(r @ np.swapaxes(r, -1, -2), np.broadcast_to(np.eye(3), r.shape), atol=1e-5)
    # A PC2 file reads back as a sequence (points only, no mesh, no rate).
    osteon.write_pc2(tmp_path / "bar.pc2", frames)
    mesh, back, fps = osteon.read_sequence(tmp_path / "bar.pc2")
    assert mesh is None and fps is None
    np.testing.assert_array_equal(back, frames)
    with pytest.raises(ValueError, match="bones"):
        osteon.deform.fit_rig(rest, frames, n + 1)
    with pytest.raises(ValueError, match=r"\(F, 240, 3\)"):
        osteon.deform.fit_rig(rest, frames[:, :10], 3)


def test_wrinkle_keeps_the_curve_length_of_a_squeezed_strip():
    """A strip of points squeezed along x: the folds along its middle line rise until
    the line, measured here, is as long as at rest; nothing moves far from it."""
    xs, ys = np.linspace(0, 1, 41), np.linspace(-0.2, 0.2, 9)
    rest = np.array([[x, y, 0.0] for y in ys for x in xs], np.float32)
    path = [4 * 41 + i for i in range(41)]  # the middle row, y = 0
    normals = np.tile(np.array([0, 0, 1], np.float32), (len(rest), 1))
    squeezed = rest * np.array([0.8, 1, 1], np.float32)
    moved, h = osteon.deform.wrinkle(rest, squeezed, normals, path, radius=0.1, waves=2)
    line = moved[path].astype(np.float64)
    length = np.linalg.norm(np.diff(line, axis=0), axis=1).sum()
    assert h > 0 and abs(length - 1.0) < 0.01
    far = np.abs(rest[:, 1]) > 0.1 + 1e-6
    np.testing.assert_array_equal(moved[far], squeezed[far])
    np.testing.assert_array_equal(moved[:, :2], squeezed[:, :2])  # along the normals only
    same, h0 = osteon.deform.wrinkle(rest, rest, normals, path, radius=0.1)
    assert h0 == 0 and np.array_equal(same, rest)
    with pytest.raises(ValueError, match="folds"):
        osteon.deform.wrinkle(rest, squeezed, normals, path, radius=0.1, waves=20)


def test_blend_shapes_sampled_and_the_scene_morphed_then_skinned(tmp_path):
    """The built-in cylinder with blend shapes: weights sampled from the animation as
    glTF interpolates them (linear between keys), and the scene at a time equal to
    numpy's morph then LBS of the file's own arrays."""
    path = tmp_path / "shapes.glb"
    assert osteon.cli_main(["osteon", "example", "blendshapes", str(path)]) == 0
    g = osteon.read_gltf(path)
    assert list(g.morph_weights(0)) == [0.0, 0.0]
    # Keys every 1/30 s: bulge = f / 30, taper = sin(pi f / 30); halfway between keys
    # 14 and 15 the weights are the keys' mean.
    w = g.morph_weights(0, "bend", 14.5 / 30)
    np.testing.assert_allclose(w, [14.5 / 30, (np.sin(np.pi * 14 / 30) + np.sin(np.pi * 15 / 30)) / 2], atol=1e-6)
    t = 0.6
    got = g.scene_mesh("bend", t)
    name, mesh, skin, weights = g.meshes[0]
    deltas, _ = g.morph_targets(0)
    morphed = mesh.positions.astype(np.float64) + np.einsum("t,tvc->vc", g.morph_weights(0, "bend", t), deltas)
    sk = g.skins[skin]
    pal = sk.palette(sk.clip("bend").sample(t)).astype(np.float64)  # (J, 4, 4)
    hom = np.c_[morphed, np.ones(len(morphed))]
    want = np.zeros_like(morphed)
    for k in range(weights.joints.shape[1]):
        m = pal[weights.joints[:, k]]
        want += weights.weights[:, k, None] * np.einsum("vab,vb->va", m, hom)[:, :3]
    np.testing.assert_allclose(got.positions, want, atol=1e-5)
    with pytest.raises(ValueError, match="method"):
        g.scene_mesh("bend", 0.1, method="skinny")
