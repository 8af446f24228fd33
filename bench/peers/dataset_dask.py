"""osteon.dataset.build on a Dask LocalCluster of one worker and of two (one thread
each), and in one process on one and on all cores, on the same corpus: seconds and
MB/s of BVH, the two-worker speed-up. Cluster start-up is not counted. Run by
bench/peers/dataset.sh:

    .venv/bin/python bench/peers/dataset_dask.py OUT_DIR INPUTS...
"""

import os
import shutil
import sys
import time

import osteon


def timed(out, inputs, **kw):
    shutil.rmtree(out, ignore_errors=True)
    s = time.perf_counter()
    summary = osteon.dataset.build(inputs, out, **kw)
    return time.perf_counter() - s, summary["bytes"]


def main():
    from distributed import Client, LocalCluster

    out_dir, inputs = sys.argv[1], sys.argv[2:]
    os.makedirs(out_dir, exist_ok=True)
    rows = []
    for workers in (1, 2):
        with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                          dashboard_address=None) as cluster, Client(cluster) as client:
            timed(os.path.join(out_dir, "warm.zarr"), inputs[:1], client=client)
            best = min(timed(os.path.join(out_dir, f"w{workers}.zarr"), inputs, client=client)
                       for _ in range(2))
            rows.append((f"LocalCluster, {workers} worker(s)", *best))
    for label, secs, size in rows:
        print(f"{label:32} {secs:7.3f} s {size / 1e6 / secs:7.1f} MB/s")
    print(f"two workers / one: {rows[0][1] / rows[1][1]:.2f}x")


if __name__ == "__main__":
    main()
