"""Motion graphs: new motion walked from captured clips (Kovar, Gleicher and Pighin 2002).

    clips = [osteon.read_bvh(p) for p in paths]          # one rig
    graph = osteon.motion.Graph.build(clips, fps=30, window=10)
    clip, report = graph.walk(60.0, seed=1)              # a minute, transitions blended
    clip, report = graph.follow(np.array([[0, 0], [0, 8]]))  # along a path (x, z)
    graph.transitions                                    # (T, 4): from clip, frame, to clip, frame
    d = osteon.motion.distance_matrix(clips, window=10)  # (N, N), NaN off the windows
    d = osteon.motion.distance_matrix(clips, client=dask_client)  # blocks on a cluster

Motion matching (Clavet 2016):

    db = osteon.motion.MatchingDatabase(clips, fps=60, mirror=True)
    db.features                                          # (N, 27) normalised features
    rows, dist = db.query(db.features[100] + 0.1, k=4)   # exact nearest rows
    db.frame(rows[0])                                    # (clip, frame) of a row
    clip, switches = db.steer(velocities)                # (F, 3) asked velocities
"""

import numpy as np

from ._osteon import motion as _motion

Graph = _motion.Graph
MatchingDatabase = _motion.MatchingDatabase


def _block(positions, starts, window, rows, cols):
    """One block of the matrix, on a worker (a module function: pickled by name)."""
    return _motion._distance_block(positions, starts, window, rows, cols)


def distance_matrix(clips, window=10, client=None, block=1024, distance="windowed"):
    """The windowed point-cloud distance (root mean square after the best floor
    alignment) from the window starting at frame i to the window ending at frame j,
    frames numbered one clip after the other, NaN where a window would leave its clip:
    an (N, N) float32 array. The clips are taken at their own frame rate (resample
    them first for another).

    With `client` (a `distributed.Client`, or a scheduler's address), the matrix is
    cut into `block` x `block` blocks computed on the cluster's workers (the core
    computes each block; the joint positions are sent to every worker once): the
    same matrix, to float rounding, for corpora one machine is too slow for.

    `distance="pose"`: the core's plain pose distance between the two windows' first
    frames instead (no window, no alignment; root mean square over the joints), for
    comparison; on one machine only.
    """
    if client is None:
        return _motion.distance_matrix(clips, window, distance)
    if distance != "windowed":
        raise ValueError(f"a Dask client computes the windowed distance, got distance={distance!r}")
    if block < 1:
        raise ValueError(f"block must be at least 1, got {block}")
    own = None
    if isinstance(client, str):
        from distributed import Client

        client = own = Client(client)
    try:
        positions, starts = _motion._window_positions(clips, window)
        n = positions.shape[0]
        starts = [int(s) for s in starts]
        shared = client.scatter(positions, broadcast=True)
        edges = list(range(0, n, block)) + [n]
        cuts = list(zip(edges[:-1], edges[1:]))
        futures = {
            (r, c): client.submit(_block, shared, starts, window, r, c, pure=False)
            for r in cuts
            for c in cuts
        }
        out = np.empty((n, n), np.float32)
        for ((r0, r1), (c0, c1)), f in futures.items():
            out[r0:r1, c0:c1] = f.result()
        return out
    finally:
        if own is not None:
            own.close()

__all__ = ["Graph", "MatchingDatabase", "distance_matrix"]
