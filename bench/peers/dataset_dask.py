"""osteon.dataset.build on a Dask LocalCluster of one worker and of two (one thread
each) on the same corpus, in interleaved rounds: seconds and MB/s of BVH, the
two-worker speed-up. Cluster start-up is not counted. Run by bench/peers/dataset.sh:

    .venv/bin/python bench/peers/dataset_dask.py OUT_DIR INPUTS...
"""

import logging
import os
import shutil
import statistics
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
    clusters = {w: LocalCluster(n_workers=w, threads_per_worker=1, processes=True,
                                dashboard_address=None, silence_logs=logging.ERROR)
                for w in (1, 2)}
    clients = {w: Client(c) for w, c in clusters.items()}
    times = {1: [], 2: []}
    size = 0
    try:
        # Rounds interleaved, so that a slower spell of the machine hits both.
        for _ in range(4):
            for w in (1, 2):
                secs, size = timed(os.path.join(out_dir, f"w{w}.zarr"), inputs, client=clients[w])
                times[w].append(secs)
    finally:
        for c in clients.values():
            c.close()
        for c in clusters.values():
            c.close()
    # The first round warms the workers (imports, page cache): not counted.
    med = {w: statistics.median(t[1:]) for w, t in times.items()}
    for w in (1, 2):
        print(f"LocalCluster, {w} worker(s): median {med[w]:.3f} s, {size / 1e6 / med[w]:.1f} MB/s "
              f"(rounds {', '.join(f'{t:.2f}' for t in times[w][1:])} s)")
    ratios = [a / b for a, b in zip(times[1][1:], times[2][1:])]
    print(f"two workers / one: {med[1] / med[2]:.2f}x (rounds {', '.join(f'{r:.2f}' for r in ratios)})")


if __name__ == "__main__":
    main()
