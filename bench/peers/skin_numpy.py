"""LBS in numpy (a gather implementation, the usual way in Python) against osteon's
kernel through the Python module, in the same run, on 100k and 1M vertices with 4
influences of 32 joints. Run by `make bench-peers`:

    .venv/bin/python bench/peers/skin_numpy.py
"""

import time

import numpy as np

import osteon


def numpy_lbs(positions, joints, weights, palette):
    m = (palette[joints] * weights[..., None, None]).sum(axis=1)
    h = np.concatenate([positions, np.ones((len(positions), 1), positions.dtype)], axis=1)
    return np.einsum("vij,vj->vi", m, h)[:, :3]


def best(f, runs):
    t = float("inf")
    for _ in range(runs):
        s = time.perf_counter()
        f()
        t = min(t, time.perf_counter() - s)
    return t


rng = np.random.default_rng(7)
pal = np.tile(np.eye(4, dtype=np.float32), (32, 1, 1))
pal[:, :3, 3] = rng.random((32, 3))
print(f"{'vertices':>9} {'numpy':>12} {'osteon':>12} {'ratio':>8}   (LBS positions, M vertices/s)")
for v in (100_000, 1_000_000):
    pos = rng.random((v, 3), dtype=np.float32)
    faces = np.arange(v - v % 3, dtype=np.uint32).reshape(-1, 3)
    joints = rng.integers(0, 32, (v, 4))
    weights = rng.random((v, 4)).astype(np.float32) + 0.01
    w = osteon.SkinWeights(joints, weights)
    mesh = osteon.Mesh(pos, faces, normals=np.tile(np.array([0, 0, 1], np.float32), (v, 1)))
    jn, wn = w.joints, w.weights
    t_np = best(lambda: numpy_lbs(pos, jn, wn, pal), 3)
    t_os = best(lambda: osteon.skin.lbs(mesh, w, pal), 10)
    print(f"{v:>9} {v / t_np / 1e6:>12.1f} {v / t_os / 1e6:>12.1f} {t_np / t_os:>7.0f}x")
