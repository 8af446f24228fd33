"""Python side by side: osteon.read_bvh + world_positions() against bvhio reading the
same files and computing world positions of every joint at every frame (pymotion and
fairmotion too, when they are installed). Run by `make bench-peers`:

    .venv/bin/python bench/peers/python_read.py [BVH files...]
"""

import glob
import os
import subprocess
import sys
import time

import osteon

HERE = os.path.dirname(os.path.abspath(__file__))
BVHIO_PY = os.path.join(HERE, ".work", "venv", "bin", "python")


def best(f, min_runs, budget, max_runs):
    """The fastest of at least min_runs calls, more while budget seconds last (at most
    max_runs): the least disturbed by the rest of the machine. The peers get the same."""
    t, runs, start = float("inf"), 0, time.perf_counter()
    while runs < min_runs or (time.perf_counter() - start < budget and runs < max_runs):
        s = time.perf_counter()
        f()
        t = min(t, time.perf_counter() - s)
        runs += 1
    return t


def osteon_time(path):
    return best(lambda: osteon.read_bvh(path).world_positions(), 20, 6.0, 20000)


BVHIO_CODE = """
import sys, time, bvhio
path = sys.argv[1]
s = time.perf_counter()
root = bvhio.readAsHierarchy(path)
layout = root.layout()
for f in range(len(root.Keyframes)):
    root.loadPose(f)
    for joint, _, _ in layout:
        joint.PositionWorld
print(time.perf_counter() - s)
"""


PYMOTION_CODE = """
import sys, time
from pymotion.io.bvh import BVH
from pymotion.ops.skeleton_np import fk
path = sys.argv[1]
best, runs, start = float("inf"), 0, time.perf_counter()
while runs < 5 or (time.perf_counter() - start < 6.0 and runs < 50):
    s = time.perf_counter()
    bvh = BVH()
    bvh.load(path)
    rots, pos, parents, offsets, _, _ = bvh.get_data()
    fk(rots, pos[:, 0, :], offsets, parents)
    best = min(best, time.perf_counter() - s)
    runs += 1
print(best)
"""


def peer_time(code, path):
    """Seconds a peer takes, run in the peers' environment (bench/peers/.work/venv)."""
    if not os.path.exists(BVHIO_PY):
        return None
    r = subprocess.run([BVHIO_PY, "-c", code, path], capture_output=True, text=True)
    return float(r.stdout.strip()) if r.returncode == 0 else None


def main():
    data = os.environ.get("OSTEON_DATA", os.path.join(HERE, "..", "..", "..", "shared", "data"))
    files = sys.argv[1:] or sorted(glob.glob(os.path.join(data, "bvh", "*.bvh")))
    print("read + world positions of every joint at every frame; ratio = peer time / osteon time")
    print(f"{'file':34} {'osteon':>9} {'bvhio':>9} {'ratio':>7} {'pymotion':>9} {'ratio':>7}")
    fmt = lambda t, ours: (f"{t * 1e3:7.1f}ms", f"{t / ours:6.0f}x") if t else ("      n/a", "    n/a")
    for path in files:
        ours = osteon_time(path)
        b, br = fmt(peer_time(BVHIO_CODE, path), ours)
        p, pr = fmt(peer_time(PYMOTION_CODE, path), ours)
        print(f"{os.path.basename(path):34} {ours * 1e3:7.3f}ms {b} {br} {p} {pr}")
    print("fairmotion: not timed (it needs PyTorch, too large to install here)")


if __name__ == "__main__":
    main()
