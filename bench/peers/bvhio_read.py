"""Times bvhio reading BVH files (the fastest of a few runs), and read + world
positions of every joint at every frame. Prints one JSON line per file."""
import json, sys, time

import bvhio

read_bvh = getattr(bvhio, "readAsBvh", None) or getattr(bvhio, "readAsBVH")
read_hierarchy = getattr(bvhio, "readAsHierarchy", None) or getattr(bvhio, "read")


def best(f, runs):
    t = float("inf")
    for _ in range(runs):
        s = time.perf_counter()
        f()
        t = min(t, time.perf_counter() - s)
    return t


for path in sys.argv[1:]:
    size = len(open(path, "rb").read())
    runs = 3 if size < 10_000_000 else 1
    t = best(lambda: read_bvh(path), runs)
    row = {"tool": f"bvhio {bvhio.__version__ if hasattr(bvhio, '__version__') else ''}".strip(),
           "file": path, "bytes": size, "read_s": t, "mb_s": size / t / 1e6}
    if size < 10_000_000:
        def world():
            root = read_hierarchy(path)
            frames = len(root.Keyframes) if hasattr(root, "Keyframes") else 0
            layout = root.layout()
            for f in range(frames):
                root.loadPose(f)
                for joint, _, _ in layout:
                    joint.PositionWorld
        row["read_world_s"] = best(world, 1)
    print(json.dumps(row), flush=True)
