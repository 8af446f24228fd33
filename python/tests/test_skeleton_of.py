"""osteon.rig.skeleton_of and retarget: a skeleton found in a bare body, a clip
carried onto it."""

import numpy as np

import osteon


def rest_positions(sk):
    """Model-space rest joints from the offsets alone (BVH rests are unrotated)."""
    off = np.asarray(sk.offsets, dtype=np.float64)
    pos = np.zeros_like(off)
    for j, p in enumerate(sk.parents):
        pos[j] = off[j] + (pos[p] if p >= 0 else 0.0)
    return pos


def test_the_template_is_found_in_the_walkers_body_and_a_clip_retargeted_onto_it():
    clip = osteon.example("walker")
    body = osteon.rig.body(clip.skeleton)
    found, report = osteon.rig.skeleton_of(body)
    assert report["humanoid"] is not None, report
    assert found.names[0] == "Hips"
    truth, mine = rest_positions(clip.skeleton), rest_positions(found)
    height = truth[:, 1].max() - truth[:, 1].min()
    shared = [n for n in found.names if n in clip.skeleton.names]
    assert len(shared) >= 17, shared
    err = [
        np.linalg.norm(mine[found.find(n)] - truth[clip.skeleton.find(n)]) for n in shared
    ]
    assert np.mean(err) < 0.03 * height, dict(zip(shared, err))
    walk = osteon.rig.retarget(clip, found)
    assert walk.num_frames == clip.num_frames
    hand = walk.world_positions()[:, found.find("LeftHand")]
    assert np.ptp(hand[:, 2]) > 0.05 * height  # the arm swings front to back
    # The curve's own joints when asked.
    plain, report = osteon.rig.skeleton_of(body, plain=True)
    assert plain.find("Hips") is None and report["humanoid"] is None


def test_a_tetrahedron_is_not_a_humanoid_and_axes_are_checked():
    mesh = osteon.Mesh(
        np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=np.float32),
        np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]], dtype=np.uint32),
    )
    sk, report = osteon.rig.skeleton_of(mesh)
    assert report["humanoid"] is None and "not a humanoid" in report["not_humanoid"]
    assert len(sk) >= 1
    try:
        osteon.rig.skeleton_of(mesh, up=[0, 1])
    except ValueError as e:
        assert "up" in str(e)
    else:
        raise AssertionError("a 2-vector for up was taken")
