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


def numpy_centers(positions, faces, joints, weights, n_joints, sigma=0.1):
    """Le and Hodgins' centres of rotation, naively: every vertex against every triangle
    (its centroid, area and mean weights), over the vertex's pairs of joints."""
    dense = np.zeros((len(positions), n_joints))
    np.add.at(dense, (np.arange(len(positions))[:, None], joints), weights)
    tri = positions[faces]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    centroid = tri.mean(axis=1)
    wt = dense[faces].mean(axis=1)  # (T, J)
    num = np.zeros((len(positions), 3))
    den = np.zeros(len(positions))
    k = joints.shape[1]
    for a in range(k):
        for c in range(a + 1, k):
            ja, jc = joints[:, a], joints[:, c]
            pa, pc = weights[:, a][:, None], weights[:, c][:, None]
            ok = ((weights[:, a] > 0) & (weights[:, c] > 0))[:, None]
            ta, tc = wt[:, ja].T, wt[:, jc].T  # (V, T)
            d = pa * tc - pc * ta
            s = np.where(ok, pa * pc * ta * tc * np.exp(-d * d / sigma**2) * area[None], 0.0)
            num += s @ centroid
            den += s.sum(axis=1)
    out = positions.copy()
    has = den > 1e-30
    out[has] = num[has] / den[has, None]
    return out


def numpy_cor(positions, joints, weights, palette, centers):
    """v' = R (v - c) + (sum_i w_i M_i) c, R from the blended quaternions (each joint's
    rotation, signed toward the first joint's hemisphere)."""
    def quat(m):  # rotation matrix -> (x, y, z, w), Shepperd's method
        r = m[:3, :3]
        t = np.trace(r)
        if t > 0:
            s = np.sqrt(t + 1) * 2
            return np.array([(r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s, 0.25 * s])
        i = int(np.argmax(np.diag(r)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = np.sqrt(1 + r[i, i] - r[j, j] - r[k, k]) * 2
        q = np.zeros(4)
        q[i] = 0.25 * s
        q[j] = (r[j, i] + r[i, j]) / s
        q[k] = (r[k, i] + r[i, k]) / s
        q[3] = (r[k, j] - r[j, k]) / s
        return q
    qs = np.array([quat(m) for m in palette])
    q = qs[joints]  # (V, K, 4)
    sign = np.sign(np.einsum("vkc,vc->vk", q, q[:, 0]))
    sign[sign == 0] = 1
    b = (q * (weights * sign)[..., None]).sum(axis=1)
    b /= np.linalg.norm(b, axis=1, keepdims=True)
    x, y, z, w = b.T
    rot = np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], 1)  # (V, 3, 3)
    moved = numpy_lbs(centers, joints, weights, palette)
    return np.einsum("vij,vj->vi", rot, positions - centers) + moved


def test_centres_of_rotation_and_cor_match_numpy(data_dir):
    g = osteon.read_gltf(data_dir / "mesh" / "Fox.glb")
    mesh, w = g.mesh, g.weights
    pos = mesh.positions.astype(np.float64)
    # Without subdividing, as the naive sum does.
    c = osteon.skin.centers_of_rotation(mesh, w, max_edge=1e9)
    assert c.shape == (1728, 3) and c.dtype == np.float32
    want = numpy_centers(pos, mesh.faces, w.joints, w.weights.astype(np.float64), 24)
    diag = np.linalg.norm(np.ptp(pos, axis=0))
    # osteon rounds weights (1/1024 a vertex's, 1/256 the triangles') to share work.
    err = np.abs(c - want).max() / diag
    print(f"centres: {err:.2e} of the diagonal from the naive sum")
    assert err < 1e-3
    pal = g.skin.palette(g.skin.clip("Walk").sample(0.3))
    p, n = osteon.skin.cor(mesh, w, pal, normals=True, centers=c)
    ref = numpy_cor(pos, w.joints, w.weights.astype(np.float64), pal.astype(np.float64), c.astype(np.float64))
    assert np.abs(p - ref).max() < 1e-4 * diag
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1, atol=1e-4)
    # Centres computed inside when not given, with the default subdivision: the
    # scene's mesh posed by the same method is that.
    inside = osteon.skin.cor(mesh, w, pal)
    s = g.scene_mesh("Walk", 0.3, method="cor")
    assert np.abs(s.positions - inside).max() < 1e-4 * diag
    with pytest.raises(ValueError, match="centres"):
        osteon.skin.cor(mesh, w, pal, centers=c[:10])
    with pytest.raises(ValueError, match="sigma"):
        osteon.skin.centers_of_rotation(mesh, w, sigma=0)


def identity_at_rest_and_rigid(skin, mesh, w, angle):
    """`skin` (an osteon.skin function) leaves the Fox where it is at rest, normals unit,
    and moves it rigidly when every joint makes one rigid motion."""
    diag = np.linalg.norm(np.ptp(mesh.positions, axis=0))
    eye = np.repeat(np.eye(4, dtype=np.float32)[None], 24, axis=0)
    p, n = skin(mesh, w, eye, normals=True)
    assert np.abs(p - mesh.positions).max() < 1e-5 * diag
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1, atol=1e-4)
    # Every joint by one rigid motion: the whole mesh by it.
    c, s_ = np.cos(angle), np.sin(angle)
    m = np.array([[c, 0, s_, 10], [0, 1, 0, -5], [-s_, 0, c, 2], [0, 0, 0, 1]], np.float32)
    moved = skin(mesh, w, np.repeat(m[None], 24, axis=0))
    want = mesh.positions @ m[:3, :3].T + m[:3, 3]
    assert np.abs(moved - want).max() < 1e-4 * diag


def test_direct_delta_mush_is_the_identity_at_rest_moves_rigidly_and_lands_near_delta_mush(data_dir):
    g = osteon.read_gltf(data_dir / "mesh" / "Fox.glb")
    mesh, w = g.mesh, g.weights
    identity_at_rest_and_rigid(osteon.skin.direct_delta_mush, mesh, w, 2.2)
    # A walk pose: near delta mush's result, nearer than LBS is.
    pal = g.skin.palette(g.skin.clip("Walk").sample(0.3))
    direct = osteon.skin.direct_delta_mush(mesh, w, pal)
    mush = osteon.skin.delta_mush(mesh, w, pal)
    lbs = osteon.skin.lbs(mesh, w, pal)
    gap = np.linalg.norm(direct - mush, axis=1)
    assert np.median(gap) < 0.5 * np.median(np.linalg.norm(lbs - mush, axis=1))
    # Computed once, applied to many poses: the same numbers.
    ddm = osteon.skin.DirectDeltaMush(mesh, w)
    np.testing.assert_array_equal(ddm.apply(pal), direct)
    p2, n2 = ddm.apply(pal, normals=True)
    np.testing.assert_array_equal(p2, direct)
    np.testing.assert_allclose(np.linalg.norm(n2, axis=1), 1, atol=1e-4)
    with pytest.raises(ValueError, match="palette"):
        ddm.apply(pal[:3])
    scene = g.scene_mesh("Walk", 0.3, method="direct-delta-mush")
    assert scene.positions.shape[0] >= 1728
    with pytest.raises(ValueError, match="direct-delta-mush"):
        g.scene_mesh("Walk", 0.3, method="direct")


def test_delta_mush_is_the_identity_at_rest_and_moves_with_a_rigid_palette(data_dir):
    g = osteon.read_gltf(data_dir / "mesh" / "Fox.glb")
    mesh, w = g.mesh, g.weights
    identity_at_rest_and_rigid(osteon.skin.delta_mush, mesh, w, 0.7)
    pal = g.skin.palette(g.skin.clip("Walk").sample(0.3))
    assert osteon.skin.delta_mush(mesh, w, pal).shape == (1728, 3)
    assert g.scene_mesh("Walk", 0.3, method="delta-mush").positions.shape[0] >= 1728
    with pytest.raises(ValueError, match="delta-mush"):
        g.scene_mesh("Walk", 0.3, method="mush")
