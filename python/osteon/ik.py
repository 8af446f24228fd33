"""Inverse kinematics: joint rotations that put a joint (a hand, a foot) where it must be.

    clip = osteon.example("walker")
    pose, info = osteon.ik.solve(clip.skeleton, clip.frame(0), {"LeftHand": (20, 100, 30)})
    pose, info = osteon.ik.solve(skeleton, pose, {"LeftHand": a, "RightHand": b, "Head": c},
                                 orientations={"LeftHand": (0, 0, 0, 1)}, translate_root=True)
    rotations, errors, iterations = osteon.ik.solve_chains(
        clip.skeleton, clip.frame(0), "LeftShoulder", "LeftHand", targets)   # (N, 3) targets

Methods: "fabrik" (default), "ccd", "dls" (damped least squares), "two-bone" (a chain
of three joints, analytic). limits: None, "dof" (one-channel BVH joints are hinges),
or a Clip (the ranges its frames use). Bone lengths never change. Several targets
(with "fabrik" or "dls") are solved together over the sub-tree that joins them.

    locked, report = osteon.ik.footlock(clip)   # feet pinned during their contacts
"""

from ._osteon import ik as _ik

solve = _ik.solve
solve_chains = _ik.solve_chains
footlock = _ik.footlock

__all__ = ["solve", "solve_chains", "footlock"]
