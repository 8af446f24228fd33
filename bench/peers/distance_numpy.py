"""The windowed distance matrix (window 10, the best floor alignment in closed form)
of one capture at its own frame rate, osteon beside numpy in one run: numpy does the
same work the same way (float32 matrix products on 2 BLAS threads for the per-frame
sums, the window sums as k shifted adds, the closed form elementwise), so that the
ratio is the implementation's, not the algorithm's.

    .venv/bin/python bench/peers/distance_numpy.py [BVH]   (default cmu_01_03.bvh)

Prints `RESULT frames osteon_ms numpy_ms max_abs_difference`.
"""

import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "2")

import numpy as np  # noqa: E402

import osteon  # noqa: E402


def numpy_matrix(pos, k):
    """pos: (N, J, 3) float32, one clip. The (N, N) matrix, NaN off the windows."""
    n, j, _ = pos.shape
    p = pos.astype(np.float64)
    p[:, :, 0] -= p[:, :, 0].mean()
    p[:, :, 2] -= p[:, :, 2].mean()
    p = p.astype(np.float32)
    x, y, z = p[:, :, 0], p[:, :, 1], p[:, :, 2]
    xz = np.concatenate([x, z], axis=1)
    zx = np.concatenate([z, -x], axis=1)
    P = xz @ xz.T
    Q = xz @ zx.T
    Y = y @ y.T
    w = n - k + 1  # windows
    Pw = sum(P[m : m + w, m : m + w] for m in range(k))
    Qw = sum(Q[m : m + w, m : m + w] for m in range(k))
    Yw = sum(Y[m : m + w, m : m + w] for m in range(k))
    W = float(k * j)
    sx = np.concatenate([[0.0], np.cumsum(x.sum(1, dtype=np.float64))])
    sz = np.concatenate([[0.0], np.cumsum(z.sum(1, dtype=np.float64))])
    sq = np.concatenate([[0.0], np.cumsum((p.astype(np.float64) ** 2).sum((1, 2)))])
    ax = ((sx[k:] - sx[:-k]) / W).astype(np.float32)
    az = ((sz[k:] - sz[:-k]) / W).astype(np.float32)
    e = ((sq[k:] - sq[:-k]) - W * (ax.astype(np.float64) ** 2 + az.astype(np.float64) ** 2)).astype(np.float32)
    C = Pw - W * (ax[:, None] * ax[None, :] + az[:, None] * az[None, :])
    S = Qw - W * (ax[:, None] * az[None, :] - az[:, None] * ax[None, :])
    d2 = (e[:, None] + e[None, :] - 2 * (Yw + np.sqrt(C * C + S * S))) / W
    win = np.sqrt(np.maximum(d2, 0))
    # Rows: window starts; columns: window ends (start + k - 1).
    out = np.full((n, n), np.nan, np.float32)
    out[:w, k - 1 :] = win
    return out


def best(f, runs=5):
    t = []
    for _ in range(runs):
        s = time.perf_counter()
        r = f()
        t.append(time.perf_counter() - s)
    return min(t) * 1e3, r


def main():
    data = Path(os.environ.get("OSTEON_DATA", "../shared/data"))
    path = sys.argv[1] if len(sys.argv) > 1 else data / "bvh" / "cmu_01_03.bvh"
    clip = osteon.read_bvh(path)
    pos = clip.world_positions()
    ours, a = best(lambda: osteon.motion.distance_matrix([clip], window=10))
    theirs, b = best(lambda: numpy_matrix(pos, 10), runs=3)
    both = np.isfinite(a) & np.isfinite(b)
    assert np.array_equal(np.isnan(a), np.isnan(b)), "the windows differ"
    diff = np.abs(a[both] ** 2 - b[both] ** 2).max()
    print(f"RESULT {clip.num_frames} {ours:.1f} {theirs:.1f} {diff:.2e}")


if __name__ == "__main__":
    main()
