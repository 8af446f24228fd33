"""Motion-matching query cost against database size: osteon's exact search beside
numpy's brute force (every row, the plain (F - q)² sum and the BLAS form
|F|² - 2 F q + |q|²) on the same database, in one run, one thread for each.

The database: the games105 clips (walk, walk and turn, run, idle, mirrored) at 60 fps,
repeated with small perturbations (each copy's joints turned by up to 0.03 rad, and up
to 0.01 rad more a frame) until it has the rows asked. The queries: rows of the real
clips' database, their trajectory values (the last 12) moved by noise (0.3 of the
group's spread a value), as a controller's are: the pose of the frame it plays, and
the trajectory it wants, near one the capture has. Queries with noise on every value
as well (`far`), which prune far less.

    .venv/bin/python bench/peers/matching_numpy.py [ROWS...]

One line a size: `RESULT rows osteon_us numpy_us numpy_blas_us far osteon_far_us`.
"""

import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

import osteon  # noqa: E402

NAMES = ["walk_forward", "walk_and_turn_left", "run_forward", "idle"]


def turns(rng, shape, angle):
    """Unit quaternions (x, y, z, w) of random axes turned by up to `angle`."""
    axis = rng.normal(size=shape + (3,))
    axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
    a = rng.uniform(-angle, angle, size=shape)[..., None] / 2
    return np.concatenate([axis * np.sin(a), np.cos(a)], axis=-1)


def qmul(a, b):
    ax, ay, az, aw = np.moveaxis(a, -1, 0)
    bx, by, bz, bw = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ],
        axis=-1,
    )


def per_query(f, queries, least=0.3):
    start, rounds = time.perf_counter(), 0
    while rounds == 0 or time.perf_counter() - start < least:
        f(queries)
        rounds += 1
    return (time.perf_counter() - start) * 1e6 / (rounds * len(queries))


def main():
    sizes = [int(a) for a in sys.argv[1:]] or [10_000, 50_000, 100_000, 500_000]
    data = Path(os.environ.get("OSTEON_DATA", "../shared/data"))
    clips = [osteon.read_bvh(data / "bvh" / f"games105_{n}.bvh") for n in NAMES]
    small = osteon.motion.MatchingDatabase(clips, mirror=True)
    base = small.clips
    rng = np.random.default_rng(5)
    f = small.features
    near = f[rng.integers(0, len(f), size=200)].copy()
    near[:, 15:] += rng.normal(0, 0.3, size=(200, 12))
    far = f[rng.integers(0, len(f), size=200)] + rng.normal(0, 0.3, size=(200, 27))
    queries, far = near.astype(np.float32), far.astype(np.float32)
    print(f"# {len(queries)} queries, database of {len(small)} rows repeated to each size")
    for rows in sizes:
        copies, have = [], 0
        while have < rows:
            for c in base:
                rot = c.rotations
                off = turns(rng, (1, rot.shape[1]), 0.03)
                rot = qmul(qmul(off, turns(rng, rot.shape[:2], 0.01)), rot)
                rot /= np.linalg.norm(rot, axis=-1, keepdims=True)
                copies.append(osteon.Clip.from_arrays(c.skeleton, c.frame_time, rot.astype(np.float32), c.translations))
                have += c.num_frames - 20
        db = osteon.motion.MatchingDatabase(copies, fps=None)
        F = db.features
        norms = (F.astype(np.float32) ** 2).sum(axis=1)

        def ours(q):
            return db.query(q, k=1)[0][:, 0]

        def numpy_plain(q):
            return np.array([((F - x) ** 2).sum(axis=1).argmin() for x in q])

        def numpy_blas(q):
            return np.array([(norms - 2.0 * (F @ x)).argmin() for x in q])

        a, b = ours(queries), numpy_plain(queries)
        d = lambda i: ((F[i] - queries) ** 2).sum(axis=1)  # noqa: E731
        assert np.allclose(d(a), d(b), rtol=1e-4, atol=1e-6), "osteon and numpy disagree"
        t_ours = per_query(ours, queries)
        t_far = per_query(ours, far)
        t_plain = per_query(numpy_plain, queries[:20])
        t_blas = per_query(numpy_blas, queries[:50])
        print(f"RESULT {len(db)} {t_ours:.2f} {t_plain:.0f} {t_blas:.0f} far {t_far:.0f}")


if __name__ == "__main__":
    main()
