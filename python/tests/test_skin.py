"""glTF characters and skinning from Python, against a numpy gather implementation."""

import numpy as np
import pytest

import osteon


def numpy_lbs(positions, joints, weights, palette):
    """v' = sum_i w_i M_i v with numpy: gather the matrices, blend, apply."""
    m = (palette[joints] * weights[..., None, None]).sum(axis=1)  # (V, 4, 4)
    h = np.concatenate([positions, np.ones((len(positions), 1), positions.dtype)], axis=1)
    return np.einsum("vij,vj->vi", m, h)[:, :3]


def test_fox_walk_matches_numpy(data_dir):
    g = osteon.read_gltf(data_dir / "mesh" / "Fox.glb")
    assert [n for n, _ in g.skin.clips] == ["Survey", "Walk", "Run"]
    mesh, w = g.mesh, g.weights
    assert mesh.positions.shape == (1728, 3) and mesh.faces.shape == (576, 3)
    assert w.joints.shape == (1728, 4)
    pose = g.skin.clip("Walk").sample(0.3)
    pal = g.skin.palette(pose)
    assert pal.shape == (24, 4, 4)
    ours = osteon.skin.lbs(mesh, w, pal)
    want = numpy_lbs(mesh.positions.astype(np.float64), w.joints, w.weights.astype(np.float64), pal.astype(np.float64))
    diag = np.linalg.norm(np.ptp(mesh.positions, axis=0))
    assert np.abs(ours - want).max() < 1e-5 * diag
    p, n = osteon.skin.dqs(mesh, w, pal, normals=True)
    assert p.shape == n.shape == (1728, 3)
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1, atol=1e-4)


def test_mesh_and_weights_from_numpy_and_checked(tmp_path):
    pos = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32)
    m = osteon.Mesh(pos, np.array([[0, 1, 2]]))
    np.testing.assert_allclose(m.normals, [[0, 0, 1]] * 3, atol=1e-6)
    w = osteon.SkinWeights(np.array([[0, 1], [1, 0], [0, 0]]), np.array([[0.25, 0.75], [1, 0], [2, 0]]))
    np.testing.assert_allclose(w.weights, [[0.75, 0.25], [1, 0], [1, 0]])
    np.testing.assert_array_equal(w.joints[0], [1, 0])
    pal = np.stack([np.eye(4), np.eye(4)]).astype(np.float32)
    pal[1, :3, 3] = [0, 0, 1]  # joint 1 moves up z by 1
    np.testing.assert_allclose(osteon.skin.lbs(m, w, pal), pos + [[0, 0, 0.75], [0, 0, 1], [0, 0, 0]], atol=1e-6)
    with pytest.raises(ValueError, match="palette"):
        osteon.skin.lbs(m, w, pal[:, :3])
    with pytest.raises(ValueError):
        osteon.skin.lbs(m, w, pal[:1])  # joint 1 missing from the palette
    with pytest.raises(ValueError):
        osteon.Mesh(pos, np.array([[0, 1, 5]]))
    out = tmp_path / "t.obj"
    m.write_obj(out)
    assert osteon.read_obj(out).faces.shape == (1, 3)


def test_rig_a_body_for_the_walker():
    clip = osteon.example("walker")
    body = osteon.rig.body(clip.skeleton, resolution=64)
    assert body.faces.shape[1] == 3 and len(body.positions) > 1000
    w, report = osteon.rig.heat_weights(body, clip.skeleton)
    assert report["pieces"] == 1 and report["blind_pieces"] == []
    np.testing.assert_allclose(w.weights.sum(axis=1), 1, atol=1e-4)
    d = osteon.rig.distance_weights(body, clip.skeleton, influences=2)
    assert d.weights.shape == (len(body.positions), 2)
    # Skin the body at frame 30 (half a second of walking forward, +Z): it goes along.
    sk = clip.skeleton
    identity = np.tile(np.array([0, 0, 0, 1], np.float32), (1, len(sk), 1))
    rest = osteon.Clip.from_arrays(sk, clip.frame_time, identity, sk.offsets[None]).frame(0).world_matrices()
    pal = (clip.frame(30).world_matrices() @ np.linalg.inv(rest)).astype(np.float32)
    moved = osteon.skin.lbs(body, w, pal)
    shift = moved.mean(axis=0) - body.positions.mean(axis=0)
    root = clip.world_positions()[30, 0] - rest[0, :3, 3]
    assert np.abs(shift[2] - root[2]) < 5, (shift, root)
