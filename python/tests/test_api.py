"""Poses built from Python, rest poses and palettes of a bare skeleton, glTF written
from Python, and times outside a clip: against numpy computations and read-backs."""

import numpy as np
import pytest

import osteon


def rest_world(skeleton):
    """Model positions of the rest pose by summing offsets down the tree (numpy)."""
    parents, offsets = skeleton.parents, skeleton.offsets.astype(np.float64)
    world = np.zeros_like(offsets)
    for j, p in enumerate(parents):
        world[j] = offsets[j] + (world[p] if p >= 0 else 0)
    return world


def test_poses_are_constructible_and_the_rest_pose_is_the_offsets():
    sk = osteon.example("walker").skeleton
    rest = osteon.Pose.rest(sk)
    np.testing.assert_allclose(rest.world_positions(), rest_world(sk), atol=1e-5)
    np.testing.assert_array_equal(sk.rest_pose().rotations, rest.rotations)
    np.testing.assert_array_equal(osteon.Pose(sk).translations, rest.translations)
    # A pose from arrays: the root turned 90 degrees about Y moves a child at +X to -Z.
    q = np.tile([0, 0, 0, 1], (len(sk), 1)).astype(np.float32)
    q[0] = [0, np.sin(np.pi / 4), 0, np.cos(np.pi / 4)]
    turned = osteon.Pose(sk, rotations=q)
    child = sk.children(0)[0]
    d = rest_world(sk)[child] - rest_world(sk)[0]
    got = turned.world_positions()[child] - turned.world_positions()[0]
    np.testing.assert_allclose(got, [d[2], d[1], -d[0]], atol=1e-4)
    with pytest.raises(ValueError):
        osteon.Pose(sk, rotations=np.zeros((len(sk), 4)))
    with pytest.raises(ValueError):
        osteon.Pose(sk, translations=np.zeros((3, 3)))


def test_bind_palettes_of_a_bare_skeleton():
    clip = osteon.example("walker")
    sk = clip.skeleton
    np.testing.assert_allclose(sk.palette(sk.rest_pose()), np.tile(np.eye(4), (len(sk), 1, 1)), atol=1e-5)
    ibm = sk.inverse_bind()
    rest_m = osteon.Pose.rest(sk).world_matrices().astype(np.float64)
    np.testing.assert_allclose(ibm @ rest_m, np.tile(np.eye(4), (len(sk), 1, 1)), atol=1e-5)
    pose = clip.frame(30)
    want = pose.world_matrices().astype(np.float64) @ np.linalg.inv(rest_m)
    np.testing.assert_allclose(sk.palette(pose), want, atol=1e-4)
    # Skinning a body with it moves the body with the walker.
    body = osteon.rig.body(sk, resolution=48)
    w = osteon.rig.distance_weights(body, sk)
    moved = osteon.skin.lbs(body, w, sk.palette(pose))
    root_shift = pose.world_positions()[0] - rest_m[0, :3, 3]
    assert abs((moved.mean(axis=0) - body.positions.mean(axis=0))[2] - root_shift[2]) < 5


def test_write_gltf_reads_back_the_same_character(tmp_path):
    clip = osteon.example("walker")
    sk = clip.skeleton
    body = osteon.rig.body(sk, resolution=48)
    w = osteon.rig.distance_weights(body, sk)
    out = tmp_path / "walker.glb"
    osteon.write_gltf(out, sk, {"walk": clip, "half": clip.trim(0, 1)}, mesh=body, weights=w)
    g = osteon.read_gltf(out)
    assert [n for n, _ in g.skin.clips] == ["walk", "half"]
    back = g.skin.clip("walk")
    assert back.num_frames == clip.num_frames and back.frame_time == clip.frame_time
    np.testing.assert_allclose(back.world_positions(), clip.world_positions(), atol=1e-3)
    assert g.mesh.positions.shape == body.positions.shape
    # A clip alone, and a list; .gltf is JSON.
    osteon.write_gltf(tmp_path / "c.gltf", sk, clip)
    assert osteon.read_gltf(tmp_path / "c.gltf").skin.clip(0).num_frames == clip.num_frames
    osteon.write_gltf(tmp_path / "l.glb", sk, [("a", clip)])
    with pytest.raises(ValueError):
        osteon.write_gltf(tmp_path / "x.glb", sk, clip, mesh=body)
    with pytest.raises(TypeError):
        osteon.write_gltf(tmp_path / "x.glb", sk, [1, 2])


def test_times_outside_a_clip_are_errors_as_on_the_command_line():
    clip = osteon.example("walker")
    with pytest.raises(ValueError, match="outside the clip"):
        clip.sample(clip.duration + 1)
    with pytest.raises(ValueError):
        clip.sample(-0.5)
    clip.sample(clip.duration)
    clip.sample(clip.duration + 1, loop=True)


def test_lenient_reads_a_file_cut_in_a_frame_line():
    text = osteon.example("walker").to_bvh()
    text = text.rstrip()
    cut = text[: text.rfind(" ") - 2]  # the last value gone, the one before cut inside
    with pytest.raises(osteon.ParseError):
        osteon.parse_bvh(cut)
    c = osteon.parse_bvh(cut, lenient=True)
    assert c.num_frames == osteon.example("walker").num_frames - 1
    assert any("cut short" in w for w in c.warnings)
