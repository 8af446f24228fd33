"""Motion graphs: new motion walked from captured clips (Kovar, Gleicher and Pighin 2002).

    clips = [osteon.read_bvh(p) for p in paths]          # one rig
    graph = osteon.motion.Graph.build(clips, fps=30, window=10)
    clip, report = graph.walk(60.0, seed=1)              # a minute, transitions blended
    graph.transitions                                    # (T, 4): from clip, frame, to clip, frame
    d = osteon.motion.distance_matrix(clips, window=10)  # (N, N), NaN off the windows
"""

from ._osteon import motion as _motion

Graph = _motion.Graph
distance_matrix = _motion.distance_matrix

__all__ = ["Graph", "distance_matrix"]
