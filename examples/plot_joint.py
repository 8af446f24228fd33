"""Plots one joint of a clip: its trajectory seen from above and from the side, and its
rotation channels over time. Writes a PNG.

    python examples/plot_joint.py walk.bvh --joint LeftHand -o hand.png
    python examples/plot_joint.py -o walker.png          # the built-in walker

Needs matplotlib (pip install osteon[plot]).
"""

import argparse

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import osteon  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("file", nargs="?", help="a BVH file (default: the built-in walker)")
    ap.add_argument("--joint", help="joint name (default: LeftHand, or the first joint with rotation channels)")
    ap.add_argument("-o", "--output", default="joint.png")
    args = ap.parse_args()

    clip = osteon.read_bvh(args.file) if args.file else osteon.example("walker")
    sk = clip.skeleton
    name = args.joint or ("LeftHand" if sk.find("LeftHand") is not None else None)
    j = sk.find(name) if name else next(i for i, c in enumerate(sk.channels) if any("rotation" in x for x in c))
    if j is None:
        ap.error(f"no joint named {name!r}; joints: {', '.join(sk.names)}")
    name = sk.names[j]

    pos = clip.world_positions()[:, j]  # (F, 3), every frame in one call
    t = np.arange(clip.num_frames) * clip.frame_time
    start = sum(len(c) for c in sk.channels[:j])
    chans = sk.channels[j]
    values = clip.channel_values[:, start : start + len(chans)]

    fig, ax = plt.subplots(1, 3, figsize=(15, 4.5))
    ax[0].plot(pos[:, 0], pos[:, 2])
    ax[0].set(title=f"{name}: seen from above", xlabel="x", ylabel="z", aspect="equal")
    ax[1].plot(pos[:, 2], pos[:, 1])
    ax[1].set(title="seen from the side", xlabel="z", ylabel="y (up)", aspect="equal")
    for k, c in enumerate(chans):
        if c.endswith("rotation"):
            ax[2].plot(t, values[:, k], label=c)
    ax[2].set(title="rotation channels", xlabel="time (s)", ylabel="degrees")
    ax[2].legend()
    fig.suptitle(f"{args.file or 'built-in walker'}: {clip.num_frames} frames at {clip.fps:.1f} fps")
    fig.tight_layout()
    fig.savefig(args.output, dpi=90)
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
