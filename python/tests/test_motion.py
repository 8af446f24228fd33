"""osteon.motion from Python: the distance matrix against a numpy search over angles,
a graph of the games105 clips, and a walk through it."""

import numpy as np
import pytest

import osteon


def clips(data_dir):
    names = ["walk_forward", "walk_and_turn_left", "run_forward", "idle"]
    return [osteon.read_bvh(data_dir / "bvh" / f"games105_{n}.bvh").resample(30.0) for n in names]


def rms_after_best_turn(a, b):
    """The smallest root mean square distance between clouds a and b (n, 3) over turns
    about Y (every 0.2 degree) and the best floor shift for each, in numpy."""
    ang = np.radians(np.arange(-180.0, 180.0, 0.2))
    c, s = np.cos(ang)[:, None], np.sin(ang)[:, None]
    bx = c * b[None, :, 0] + s * b[None, :, 2]
    bz = -s * b[None, :, 0] + c * b[None, :, 2]
    dx = a[None, :, 0] - bx
    dz = a[None, :, 2] - bz
    dx -= dx.mean(axis=1, keepdims=True)
    dz -= dz.mean(axis=1, keepdims=True)
    dy = a[None, :, 1] - b[None, :, 1]
    return np.sqrt(((dx * dx + dz * dz + dy * dy).mean(axis=1)).min())


def test_distance_matrix_against_numpy(data_dir):
    cs = clips(data_dir)[:2]
    k = 10
    d = osteon.motion.distance_matrix(cs, window=k)
    pos = np.concatenate([c.world_positions().astype(np.float64) for c in cs])
    n = pos.shape[0]
    assert d.shape == (n, n) and d.dtype == np.float32
    starts = np.cumsum([0] + [c.num_frames for c in cs])
    rng = np.random.default_rng(3)
    checked = 0
    for i, j in rng.integers(0, n, size=(150, 2)):
        ci = np.searchsorted(starts, i, side="right") - 1
        cj = np.searchsorted(starts, j, side="right") - 1
        valid = i + k <= starts[ci + 1] and j + 1 - k >= starts[cj]
        assert np.isfinite(d[i, j]) == valid, (i, j)
        if not valid:
            continue
        a = pos[i:i + k].reshape(-1, 3)
        b = pos[j + 1 - k:j + 1].reshape(-1, 3)
        assert abs(d[i, j] - rms_after_best_turn(a, b)) < 2e-3 * (1 + d[i, j]), (i, j)
        checked += 1
    assert checked > 40


def test_graph_and_walk(data_dir):
    g = osteon.motion.Graph.build(clips(data_dir), fps=30, window=10)
    t = g.transitions
    assert t.dtype == np.int64 and t.ndim == 2 and t.shape[1] == 4 and len(t) > 0
    clip, report = g.walk(20.0, seed=4)
    assert clip.num_frames == round(20.0 / g.frame_time)
    assert len(report["transitions"]) > 0
    rows = {tuple(r) for r in t.tolist()}
    for u in report["transitions"]:
        assert (*u["from"], *u["to"]) in rows
    again, _ = g.walk(20.0, seed=4)
    np.testing.assert_array_equal(clip.world_positions(), again.world_positions())
    with pytest.raises(ValueError, match="skeleton"):
        osteon.motion.Graph.build([clips(data_dir)[0], osteon.example("walker")])
    with pytest.raises(ValueError, match="seconds"):
        g.walk(-1.0)


def test_a_walk_follows_a_path(data_dir):
    graph = osteon.motion.Graph.build(clips(data_dir))
    a = np.linspace(0.0, np.pi, 25)
    path = np.stack([4.0 * (1.0 - np.cos(a)), 4.0 * np.sin(a)], axis=1)  # half a circle, left
    clip, report = graph.follow(path)
    root = clip.world_positions()[:, 0][:, [0, 2]]
    # Distance of each root point to the path's polyline.
    seg_a, seg_b = path[:-1], path[1:]
    d = seg_b - seg_a
    t = np.clip(((root[:, None, :] - seg_a) * d).sum(-1) / (d * d).sum(-1), 0.0, 1.0)
    off = np.linalg.norm(root[:, None, :] - (seg_a + t[..., None] * d), axis=-1).min(axis=1)
    assert off.mean() < 0.25 and off.max() < 0.8
    assert np.linalg.norm(root[-1] - path[-1]) < 0.8
    assert report["transitions"] and report["segments"]
    with pytest.raises(ValueError, match="two distinct points"):
        graph.follow(np.zeros((3, 2), np.float32))
    with pytest.raises(ValueError, match="shape"):
        graph.follow(np.zeros((3, 3), np.float32))


def test_distance_matrix_on_a_dask_cluster_is_the_same_matrix(data_dir):
    from distributed import Client, LocalCluster

    cs = clips(data_dir)
    here = osteon.motion.distance_matrix(cs, window=10)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        with Client(cluster) as client:
            # Blocks that do not divide the matrix, and straddle clips.
            there = osteon.motion.distance_matrix(cs, window=10, client=client, block=97)
            assert len(client.scheduler_info()["workers"]) == 2
        # A scheduler's address is taken the same way.
        again = osteon.motion.distance_matrix(cs[:2], window=10, client=cluster.scheduler_address, block=128)
    assert there.shape == here.shape and there.dtype == np.float32
    assert np.array_equal(np.isnan(there), np.isnan(here))
    # To float rounding of the squared distance (the sums are added in another order
    # in blocks of another size; near zero the square root magnifies it).
    np.testing.assert_allclose(there**2, here**2, rtol=1e-5, atol=1e-6, equal_nan=True)
    n2 = sum(c.num_frames for c in cs[:2])
    alone = osteon.motion.distance_matrix(cs[:2], window=10)
    assert again.shape == (n2, n2)
    np.testing.assert_allclose(again**2, alone**2, rtol=1e-5, atol=1e-6, equal_nan=True)
    with pytest.raises(ValueError, match="block"):
        osteon.motion.distance_matrix(cs, client="tcp://127.0.0.1:1", block=0)


def test_the_plain_pose_distance_for_comparison(data_dir):
    cs = clips(data_dir)[:2]
    k = 10
    d = osteon.motion.distance_matrix(cs, window=k, distance="pose")
    w = osteon.motion.distance_matrix(cs, window=k)
    assert np.array_equal(np.isnan(d), np.isnan(w))
    pos = np.concatenate([c.world_positions().astype(np.float64) for c in cs])
    rng = np.random.default_rng(5)
    for i, e in rng.integers(0, d.shape[0], size=(200, 2)):
        if np.isnan(d[i, e]):
            continue
        want = np.sqrt(((pos[i] - pos[e - k + 1]) ** 2).sum(axis=1).mean())
        assert abs(d[i, e] - want) <= 1e-3 * (1 + want)
    # Without the floor alignment, a clip's frames are only close to themselves where
    # the character stands: the pose distance connects these two clips into no loop,
    # where the windowed distance does (what the comparison shows).
    assert len(osteon.motion.Graph.build(cs).transitions) > 0
    with pytest.raises(ValueError, match="no cycle"):
        osteon.motion.Graph.build(cs, distance="pose")
    with pytest.raises(ValueError, match="windowed"):
        osteon.motion.distance_matrix(cs, distance="angles")
