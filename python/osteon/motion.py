"""Motion graphs: new motion walked from captured clips (Kovar, Gleicher and Pighin 2002).

    clips = [osteon.read_bvh(p) for p in paths]          # one rig
    graph = osteon.motion.Graph.build(clips, fps=30, window=10)
    clip, report = graph.walk(60.0, seed=1)              # a minute, transitions blended
    clip, report = graph.follow(np.array([[0, 0], [0, 8]]))  # along a path (x, z)
    graph.transitions                                    # (T, 4): from clip, frame, to clip, frame
    d = osteon.motion.distance_matrix(clips, window=10)  # (N, N), NaN off the windows

Motion matching (Clavet 2016):

    db = osteon.motion.MatchingDatabase(clips, fps=60, mirror=True)
    db.features                                          # (N, 27) normalised features
    rows, dist = db.query(db.features[100] + 0.1, k=4)   # exact nearest rows
    db.frame(rows[0])                                    # (clip, frame) of a row
    clip, switches = db.steer(velocities)                # (F, 3) asked velocities
"""

from ._osteon import motion as _motion

Graph = _motion.Graph
MatchingDatabase = _motion.MatchingDatabase
distance_matrix = _motion.distance_matrix

__all__ = ["Graph", "MatchingDatabase", "distance_matrix"]
