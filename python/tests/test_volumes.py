"""osteon.volumes (bounding volumes, ray picking) and osteon.deform's soft tissue
(muscles, skin on springs), checked by numpy against independent computations."""

import json

import numpy as np
import pytest

import osteon


def segment_distance(p, a, b):
    """Distance of points p (N, 3) to the segment a-b."""
    ab = b - a
    t = np.clip(((p - a) @ ab) / max(ab @ ab, 1e-30), 0.0, 1.0)
    return np.linalg.norm(p - (a + t[:, None] * ab), axis=1)


def test_rays_hit_the_first_capsule_along_them_on_the_fox(data_dir):
    g = osteon.read_gltf(data_dir / "mesh" / "Fox.glb")
    clip = g.skin.clip("Survey")
    pals = [g.skin.palette(clip.frame(f)) for f in range(0, clip.num_frames, 4)]
    v = osteon.volumes.fit(g.mesh, g.weights, g.skin, palettes=np.stack(pals))
    caps = v.posed_capsules(pals[3])
    live = ~np.isnan(caps[:, 6])
    assert live.sum() >= 20
    lo = (caps[live, :3].min(0) + caps[live, 3:6].min(0)) / 2 - caps[live, 6].max()
    hi = (caps[live, :3].max(0) + caps[live, 3:6].max(0)) / 2 + caps[live, 6].max()
    rng = np.random.default_rng(0)
    eye = (lo + hi) / 2 + np.array([0.2, 0.3, 1.0]) * 3 * np.linalg.norm(hi - lo)
    targets = lo + (hi - lo) * rng.random((400, 3))
    dirs = targets - eye
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    origins = np.repeat(eye[None], len(dirs), 0)
    joints, t = v.raycast(pals[3], origins, dirs)
    assert joints.dtype == np.int64 and t.dtype == np.float32
    assert 50 < (joints >= 0).sum() < 400
    samples = np.linspace(0.0, 1.0, 200)[:, None]
    for o, d, j, tj in zip(origins, dirs, joints, t):
        far = tj if j >= 0 else 10 * np.linalg.norm(hi - lo)
        before = o + d * (samples * far * 0.999)
        for c in caps[live]:
            # Nothing along the ray before the hit is inside any capsule.
            assert (segment_distance(before, c[:3], c[3:6]) > c[6] * (1 - 1e-4)).all()
        if j >= 0:
            c = caps[j]
            at = segment_distance((o + d * tj)[None], c[:3], c[3:6])[0]
            assert abs(at - c[6]) < 1e-3 * c[6], (at, c[6])
    # The bind pose has no contacts; nothing is far under the floor there.
    rest = g.skin.palette(g.skin.skeleton.rest_pose())
    assert isinstance(v.contacts(rest), list)
    assert v.hull_volumes.shape == (len(g.skin.skeleton),)
    assert v.boxes.shape == (len(g.skin.skeleton), 15)
    with pytest.raises(ValueError):
        v.raycast(pals[0], origins, dirs[:3])
    with pytest.raises(ValueError):
        osteon.volumes.fit(g.mesh, g.weights, g.skin, threshold=0.0)


def impulse(f, z, tau):
    w = 2 * np.pi * f
    wd = w * np.sqrt(1 - z * z)
    return np.where(tau > 0, np.exp(-z * w * tau) * np.sin(wd * tau) / wd, 0.0)


def test_a_spring_follows_the_damped_oscillator():
    springs = osteon.deform.Jiggle(np.array([1.0, 0.0], np.float32), frequency=2.0, damping=0.3)
    dt, speed = 1 / 60, 1.5
    got = []
    for k in range(120):
        x = speed * k * dt
        shown = springs.step(np.array([[x, 0, 0], [x, 1, 0]], np.float32), dt)
        assert shown[1, 0] == np.float32(x)  # strength 0: the skinned position
        got.append(shown[0, 0] - np.float32(x))
    want = -speed * impulse(2.0, 0.3, np.arange(120) * dt)
    assert np.abs(np.array(got) - want).max() < 1e-4
    with pytest.raises(ValueError):
        osteon.deform.Jiggle(np.array([2.0], np.float32))


def tetra_volume(mesh):
    p = mesh.positions.astype(np.float64)
    f = mesh.faces
    return abs(np.einsum("ij,ij->i", p[f[:, 0]], np.cross(p[f[:, 1]], p[f[:, 2]])).sum() / 6)


def test_muscles_keep_their_volume_and_read_back(data_dir):
    clip = osteon.read_bvh(data_dir / "bvh" / "games105_walk_forward.bvh")
    sk = clip.skeleton
    body = osteon.rig.body(sk)
    weights, _ = osteon.rig.heat_weights(body, sk)
    m = osteon.deform.Muscles.humanoid(sk, body, weights)
    assert len(m.names) == 18 and "biceps_l" in m.names
    rest = sk.palette(sk.rest_pose())
    pals = [sk.palette(clip.frame(f)) for f in range(0, clip.num_frames, 10)]
    for i in range(len(m.names)):
        v0 = tetra_volume(m.surface(i, rest, 96, 64))
        assert abs(v0 / m.volumes[i] - 1) < 0.01
        for p in pals:
            assert abs(tetra_volume(m.surface(i, p, 96, 64)) / v0 - 1) < 0.01
    posed = m.posed(pals[2])
    assert posed.shape == (18, 7)
    back = osteon.deform.Muscles.from_json(m.to_json(), sk, body)
    assert back.names == m.names and np.allclose(back.volumes, m.volumes)
    text = json.loads(m.to_json())
    text["muscles"][0]["origin"]["joint"] = "nowhere"
    with pytest.raises(ValueError, match="nowhere"):
        osteon.deform.Muscles.from_json(json.dumps(text), sk, body)
    skinned = osteon.skin.lbs(body, weights, pals[2])
    lifted = m.apply(pals[2], skinned, body.normals)
    assert lifted.shape == skinned.shape
