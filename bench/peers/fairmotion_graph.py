"""fairmotion's motion graph (FAIR's library, its main.py defaults, 2 workers) beside
`osteon graph` on the same BVH files, in one run: the time to build a graph from files
read (each side's own reading), best of RUNS. Not the same work: fairmotion cuts the
clips into 1.5 s nodes and compares them by a weighted pose and velocity difference;
osteon compares every pair of 10-frame windows (Kovar's point clouds).

    python fairmotion_graph.py OSTEON_BIN FILE.bvh...
"""
import logging
import os
import subprocess
import sys
import time

logging.disable(logging.CRITICAL)
from fairmotion.core import velocity  # noqa: E402
from fairmotion.data import bvh  # noqa: E402
from fairmotion.tasks.motion_graph import motion_graph as graph  # noqa: E402
from fairmotion.utils import utils  # noqa: E402
from fairmotion.core import motion as _motion  # noqa: E402

# fairmotion 0.0.4 (the release on the package index) asks a joint for `child_joint`
# where the class has `child_joints` (core/motion.py, num_end_effectors): the name it
# meant, so that its own defaults run.
if not hasattr(_motion.Joint, "child_joint"):
    _motion.Joint.child_joint = property(lambda self: self.child_joints)

RUNS = int(os.environ.get("RUNS", "3"))


def fairmotion(files):
    t = time.perf_counter()
    motions = [bvh.load(f, v_up_skel=utils.str_to_axis("y"), v_face_skel=utils.str_to_axis("z"),
                        v_up_env=utils.str_to_axis("z")) for f in files]
    skel = motions[0].skel
    mv = []
    for m in motions:
        m.set_skeleton(skel)
        mv.append(velocity.MotionWithVelocity.from_motion(m))
    mg = graph.MotionGraph(motions=mv, motion_files=files, skel=skel, base_length=1.5, blend_length=0.5)
    mg.construct(w_joints=None, w_joint_pos=8.0, w_joint_vel=2.0, w_root_pos=0.5, w_root_vel=1.5,
                 w_ee_pos=3.0, w_ee_vel=1.0, w_trajectory=1.0, diff_threshold=5.0, num_workers=2)
    mg.reduce(method="scc")
    return time.perf_counter() - t, mg.graph.number_of_nodes(), mg.graph.number_of_edges()


def osteon(binary, files, out):
    t = time.perf_counter()
    r = subprocess.run([binary, "graph", *files, "-o", out], capture_output=True, text=True, check=True)
    return time.perf_counter() - t, r.stderr.strip().splitlines()[0]


def main():
    binary, files = sys.argv[1], sys.argv[2:]
    out = os.path.join(os.path.dirname(os.path.abspath(__file__)), ".work", "graph.json")
    ours = min(osteon(binary, files, out)[0] for _ in range(RUNS))
    line = osteon(binary, files, out)[1]
    theirs = min((fairmotion(files) for _ in range(RUNS)), key=lambda r: r[0])
    names = " ".join(os.path.basename(f) for f in files)
    print(f"{names}")
    print(f"  osteon graph (read, 30 fps, build, write): {ours * 1e3:.1f} ms  [{line}]")
    print(f"  fairmotion (read, construct 2 workers, scc): {theirs[0] * 1e3:.1f} ms ({theirs[1]} nodes, {theirs[2]} edges)")
    print(f"  ratio {theirs[0] / ours:.0f}x")


if __name__ == "__main__":
    main()
