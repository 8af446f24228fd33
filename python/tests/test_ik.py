"""osteon.ik from Python: targets reached (checked by the module's own forward
kinematics and an independent numpy one), limits held, many targets on all cores."""

import numpy as np
import pytest

import osteon


def numpy_fk(skeleton, rotations):
    """World joint positions from local quaternions (x, y, z, w) and the rest offsets."""
    def rot(q):
        x, y, z, w = q.astype(np.float64)
        return np.array([
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ])
    parents, offsets = skeleton.parents, skeleton.offsets.astype(np.float64)
    world_r, world_p = [None] * len(parents), np.zeros((len(parents), 3))
    for j, p in enumerate(parents):
        r = rot(rotations[j])
        if p < 0:
            world_r[j], world_p[j] = r, offsets[j]
        else:
            world_r[j], world_p[j] = world_r[p] @ r, world_p[p] + world_r[p] @ offsets[j]
    return world_p


def test_solve_puts_a_hand_on_a_target():
    clip = osteon.example("walker")
    sk = clip.skeleton
    start = osteon.Pose(sk, rotations=clip.frame(0).rotations)  # rest offsets, frame 0's turns
    hand = sk.find("LeftHand")
    target = start.world_positions()[hand] + np.array([5.0, 10.0, 8.0])
    for method in ["fabrik", "ccd", "dls"]:
        pose, info = osteon.ik.solve(sk, start, {"LeftHand": tuple(target)}, method=method, tolerance=1e-3)
        assert info["LeftHand"]["converged"], (method, info)
        np.testing.assert_allclose(pose.world_positions()[hand], target, atol=2e-3)
        np.testing.assert_allclose(numpy_fk(sk, pose.rotations)[hand], target, atol=5e-3)
    with pytest.raises(KeyError):
        osteon.ik.solve(sk, start, {"Tail": (0, 0, 0)})
    with pytest.raises(ValueError, match="method"):
        osteon.ik.solve(sk, start, {"LeftHand": (0, 0, 0)}, method="magic")


def test_solve_chains_many_targets_on_all_cores():
    sk = osteon.Skeleton(["j%d" % k for k in range(11)], [-1] + list(range(10)),
                         np.array([[0, 0, 0]] + [[1, 0, 0]] * 10, np.float32))
    rest = osteon.Pose.rest(sk)
    rng = np.random.default_rng(5)
    d = rng.normal(size=(2000, 3))
    targets = d / np.linalg.norm(d, axis=1, keepdims=True) * rng.uniform(1, 9, (2000, 1))
    for dtype in (np.float32, np.float64):
        rot, err, its = osteon.ik.solve_chains(sk, rest, "j0", "j10", targets.astype(dtype), tolerance=1e-3)
        assert rot.shape == (2000, 11, 4) and err.shape == (2000,) and its.shape == (2000,)
        assert (err < 1e-3).all(), err.max()
        for i in range(0, 2000, 97):
            np.testing.assert_allclose(numpy_fk(sk, rot[i])[10], targets[i], atol=3e-3)
    # Beyond reach: the chain straight towards the target.
    rot, err, _ = osteon.ik.solve_chains(sk, rest, 0, 10, np.array([[0, 20.0, 0]]))
    np.testing.assert_allclose(numpy_fk(sk, rot[0])[10], [0, 10, 0], atol=1e-3)
    assert err[0] == pytest.approx(10, abs=1e-3)


def test_limits_hold_the_lecture_arm_to_its_hinges(test_file):
    clip = osteon.read_bvh(test_file("lecture_arm.bvh"))
    sk = clip.skeleton
    tip = len(sk) - 1
    targets = np.random.default_rng(1).uniform(-100, 100, (200, 3))
    rot, _, _ = osteon.ik.solve_chains(sk, osteon.Pose.rest(sk), 0, tip, targets, limits="dof")
    assert np.abs(rot[:, :, :2]).max() < 1e-5  # turns about Z only
    rot, _, _ = osteon.ik.solve_chains(sk, osteon.Pose.rest(sk), 0, tip, targets, method="ccd", limits=clip)
    assert np.abs(rot[:, :, :2]).max() < 1e-5


def test_footlock_removes_the_skating_of_a_root_moving_too_far(data_dir):
    clip = osteon.read_bvh(data_dir / "bvh" / "games105_walk_forward.bvh")
    t = clip.translations.copy()
    t[:, 0, [0, 2]] = t[0, 0, [0, 2]] + 1.15 * (t[:, 0, [0, 2]] - t[0, 0, [0, 2]])
    skating = osteon.Clip.from_arrays(clip.skeleton, clip.frame_time, clip.rotations, t)
    locked, report = osteon.ik.footlock(skating)
    assert len(report) >= 2 and {r["foot"] for r in report} == {"lAnkle", "rAnkle"}
    before = sum(r["sliding_before"] for r in report)
    after = sum(r["sliding_after"] for r in report)
    assert after < 0.2 * before, (before, after)
    assert locked.num_frames == clip.num_frames


def test_dls_moves_both_hands_and_the_head_at_once(data_dir):
    clip = osteon.read_bvh(data_dir / "bvh" / "cmu_01_03.bvh")
    sk = clip.skeleton
    start, later = clip.frame(0), clip.frame(900)
    names = ["LeftHand", "RightHand", "Head"]
    tips = [sk.find(n) for n in names]
    # Their lowest common ancestor: the sub-tree that moves them starts there.
    def up(j):
        out = [j]
        while sk.parents[out[-1]] >= 0:
            out.append(int(sk.parents[out[-1]]))
        return out
    common = [j for j in up(tips[0]) if all(j in up(t) for t in tips[1:])][0]
    # Frame 900's hands and head relative to that joint, put on frame 0's.
    a, b = start.world_matrices().astype(np.float64), later.world_matrices().astype(np.float64)
    move = a[common] @ np.linalg.inv(b[common])
    targets = {}
    for n, t in zip(names, tips):
        p = move @ np.append(b[t][:3, 3], 1.0)
        targets[n] = tuple(p[:3])
    pose, info = osteon.ik.solve(sk, start, targets, method="dls", tolerance=0.05, iterations=200)
    for n, t in zip(names, tips):
        assert info[n]["converged"], info
        np.testing.assert_allclose(pose.world_positions()[t], targets[n], atol=0.06)


def quat_of(m):
    """A unit quaternion (x, y, z, w) of a rotation matrix (Shepperd's method)."""
    t = np.trace(m)
    if t > 0:
        s = 2.0 * np.sqrt(1.0 + t)
        q = [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, s / 4]
    else:
        i = int(np.argmax(np.diag(m)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + m[i, i] - m[j, j] - m[k, k])
        q = [0.0] * 4
        q[i], q[j], q[k] = s / 4, (m[j, i] + m[i, j]) / s, (m[k, i] + m[i, k]) / s
        q[3] = (m[k, j] - m[j, k]) / s
    return np.array(q) / np.linalg.norm(q)


def test_fabrik_together_with_an_orientation_and_a_root_that_moves(data_dir):
    clip = osteon.read_bvh(data_dir / "bvh" / "cmu_01_03.bvh")
    sk = clip.skeleton
    start, later = clip.frame(0), clip.frame(600)
    a, b = start.world_matrices().astype(np.float64), later.world_matrices().astype(np.float64)
    move = a[0] @ np.linalg.inv(b[0])  # frame 600 carried onto frame 0's root
    names = ["LeftHand", "RightHand"]
    targets = {n: tuple((move @ b[sk.find(n)])[:3, 3]) for n in names}
    hand = move @ b[sk.find("LeftHand")]
    turn = quat_of(hand[:3, :3] / np.linalg.norm(hand[:3, 0]))
    pose, info = osteon.ik.solve(sk, start, targets, method="fabrik", tolerance=0.05,
                                 iterations=200, orientations={"LeftHand": tuple(turn)})
    assert all(info[n]["converged"] for n in names), info
    got = pose.world_matrices().astype(np.float64)
    for n in names:
        np.testing.assert_allclose(got[sk.find(n)][:3, 3], targets[n], atol=0.051)
    r = got[sk.find("LeftHand")][:3, :3]
    cos = (np.trace(hand[:3, :3].T @ r) - 1) / 2
    assert np.arccos(min(1.0, cos)) < 0.01, np.degrees(np.arccos(min(1.0, cos)))
    # Pulled 30 units forward: out of the arms' reach unless the root may move.
    far = {n: tuple(np.array(p) + [0.0, 0.0, 30.0]) for n, p in targets.items()}
    roots = {n: "Hips" for n in names}
    _, info = osteon.ik.solve(sk, start, far, method="dls", tolerance=0.05, roots=roots)
    assert not any(i["converged"] for i in info.values())
    moved, info = osteon.ik.solve(sk, start, far, method="dls", tolerance=0.05, roots=roots,
                                  translate_root=True)
    assert all(i["converged"] for i in info.values()), info
    shift = moved.world_positions()[0] - start.world_positions()[0]
    assert shift[2] > 10.0, shift
    with pytest.raises(ValueError, match="orientation but no target"):
        osteon.ik.solve(sk, start, targets, orientations={"Head": (0, 0, 0, 1)})
