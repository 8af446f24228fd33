"""The dataset peer: a loop over pymotion (upc-pymotion, the fastest Python BVH reader
measured here) computing the features `osteon dataset` computes by default
(hemisphere-continuous quaternions, 6D, world and root-relative positions, velocities,
root trajectory and heading, foot contacts by height and speed) and writing the same
arrays with numpy (one .npy per array and clip, uncompressed), with the statistics.
Prints the seconds and MB/s for the files given. Run in the peers' environment:

    bench/peers/.work/venv/bin/python bench/peers/dataset_pymotion.py OUT_DIR FILES...
"""

import os
import sys
import time

import numpy as np
from pymotion.io.bvh import BVH
from pymotion.ops.skeleton_np import fk
from pymotion.rotations import ortho6d_np


def side_joint(names, side, words):
    for i, n in enumerate(names):
        low = n.lower()
        if low.startswith(side) and any(w in low for w in words):
            return i
    return None


def features(path):
    bvh = BVH()
    bvh.load(path)
    rots, pos, parents, offsets, _, _ = bvh.get_data()
    names = list(bvh.data["names"])
    dt = float(bvh.data["frame_time"])
    world, _ = fk(rots, pos[:, 0, :], offsets, parents)
    out = {"quaternions": rots.astype(np.float32),
           "rot6d": ortho6d_np.from_quat(rots).reshape(rots.shape[0], rots.shape[1], 6).astype(np.float32),
           "positions_world": world.astype(np.float32)}
    # Heading from the hips' line (left minus right, its perpendicular on the floor).
    lh = side_joint(names, "l", ("upleg", "hip", "thigh"))
    rh = side_joint(names, "r", ("upleg", "hip", "thigh"))
    lat = world[:, lh] - world[:, rh]
    facing = np.stack([-lat[:, 2], np.zeros(len(lat)), lat[:, 0]], -1)
    angle = np.arctan2(facing[:, 0], facing[:, 2])
    root = world[:, 0]
    c, s = np.cos(angle), np.sin(angle)
    rel = world - np.stack([root[:, 0], np.zeros(len(root)), root[:, 2]], -1)[:, None]
    local = np.stack([c[:, None] * rel[..., 0] - s[:, None] * rel[..., 2], rel[..., 1],
                      s[:, None] * rel[..., 0] + c[:, None] * rel[..., 2]], -1)
    out["positions_local"] = local.astype(np.float32)
    vel = np.zeros_like(world)
    vel[1:-1] = (world[2:] - world[:-2]) / (2 * dt)
    vel[0], vel[-1] = (world[1] - world[0]) / dt, (world[-1] - world[-2]) / dt
    out["velocities"] = vel.astype(np.float32)
    out["root"] = np.stack([root[:, 0], root[:, 2], c, s], -1).astype(np.float32)
    h = world[0, :, 1].max() - world[0, :, 1].min()
    feet = [side_joint(names, side, ("foot", "ankle")) for side in ("l", "r")]
    contacts = []
    for f in feet:
        p = world[:, f]
        speed = np.linalg.norm(vel[:, f], axis=-1)
        contacts.append((p[:, 1] - p[:, 1].min() < 0.04 * h) & (speed < 0.2 * h))
    out["contacts"] = np.stack(contacts, -1).astype(np.uint8)
    return out


def main():
    out_dir, files = sys.argv[1], sys.argv[2:]
    os.makedirs(out_dir, exist_ok=True)
    start = time.perf_counter()
    sums = {}
    size = 0
    for k, path in enumerate(files):
        size += os.path.getsize(path)
        arrays = features(path)
        for name, a in arrays.items():
            np.save(os.path.join(out_dir, f"{k:05d}_{name}.npy"), a)
            # Statistics per skeleton (its joint count) and feature, as osteon keeps.
            x = a.astype(np.float64).reshape(len(a), -1)
            key = f"{name}_{x.shape[1]}"
            n, s1, s2 = sums.get(key, (0, 0.0, 0.0))
            sums[key] = (n + len(x), s1 + x.sum(0), s2 + (x * x).sum(0))
    stats = {}
    for key, (n, s1, s2) in sums.items():
        stats[f"{key}_mean"] = s1 / n
        stats[f"{key}_std"] = np.sqrt(np.maximum(s2 / n - (s1 / n) ** 2, 0))
    np.savez(os.path.join(out_dir, "stats.npz"), **stats)
    secs = time.perf_counter() - start
    print(f"{secs:.3f} s {size / 1e6 / secs:.2f} MB/s")


if __name__ == "__main__":
    main()
