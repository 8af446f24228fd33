"""The Python module against independent numpy computations and the files' own text."""

import subprocess
import sys

import numpy as np
import pytest

import osteon


def naive_motion(path):
    """The MOTION numbers of a BVH file, read with plain Python: (F, C) float32."""
    text = open(path, newline="").read()
    lines = text.splitlines()
    at = next(i for i, l in enumerate(lines) if l.strip().lower().startswith("frame time"))
    rows = [l.split() for l in lines[at + 1 :] if l.strip()]
    return np.array(rows, dtype=np.float64).astype(np.float32)


def axis_rotation(axis, deg):
    """(F, 4, 4) rotation matrices about a principal axis, angles in degrees."""
    a = np.radians(deg.astype(np.float64))
    c, s = np.cos(a), np.sin(a)
    m = np.zeros((len(a), 4, 4))
    m[:, 3, 3] = 1
    i, j = {"X": (1, 2), "Y": (2, 0), "Z": (0, 1)}[axis]
    k = 3 - i - j
    m[:, k, k] = 1
    m[:, i, i] = c
    m[:, i, j] = -s
    m[:, j, i] = s
    m[:, j, j] = c
    return m


def numpy_world_positions(skeleton, values):
    """Forward kinematics for every frame at once in f64, from the channel values in
    file order: translate (OFFSET, position channels replacing it), then rotate by each
    rotation channel in the order listed."""
    frames = len(values)
    parents = skeleton.parents
    offsets = skeleton.offsets.astype(np.float64)
    world = np.zeros((frames, len(parents), 4, 4))
    col = 0
    for j, chans in enumerate(skeleton.channels):
        t = np.repeat(offsets[j][None, :], frames, axis=0)
        r = np.repeat(np.eye(4)[None], frames, axis=0)
        for name in chans:
            v = values[:, col]
            col += 1
            axis = name[0]
            if name.endswith("position"):
                t[:, "XYZ".index(axis)] = v
            else:
                r = r @ axis_rotation(axis, v)
        local = r.copy()
        local[:, :3, 3] = t
        world[:, j] = local if parents[j] < 0 else world[:, parents[j]] @ local
    return world[:, :, :3, 3]


def test_every_real_file_reads_and_matches_numpy(bvh_files):
    for path in bvh_files:
        clip = osteon.read_bvh(path)
        values = naive_motion(path)
        assert clip.channel_values.shape == values.shape
        np.testing.assert_array_equal(clip.channel_values, values)
        pos = clip.world_positions()
        assert pos.shape == (clip.num_frames, clip.num_joints, 3)
        assert pos.dtype == np.float32 and pos.flags["C_CONTIGUOUS"]
        want = numpy_world_positions(clip.skeleton, values.astype(np.float64))
        height = np.ptp(want[0, :, 1])
        assert np.abs(pos - want).max() <= 1e-4 * height, path.name


def test_round_trip_through_a_file(bvh_files, tmp_path):
    for path in bvh_files:
        a = osteon.read_bvh(path)
        out = tmp_path / path.name
        a.write_bvh(out)
        b = osteon.read_bvh(out)
        np.testing.assert_array_equal(a.channel_values, b.channel_values)
        np.testing.assert_array_equal(a.rotations, b.rotations)
        assert a.frame_time == b.frame_time
        assert a.skeleton.names == b.skeleton.names
        assert osteon.parse_bvh(a.to_bvh()).num_frames == a.num_frames


def test_known_facts_of_the_cmu_file(data_dir):
    clip = osteon.read_bvh(data_dir / "bvh" / "cmu_01_03.bvh")
    assert clip.num_frames == 4511
    assert clip.frame_time == pytest.approx(0.0083333)
    sk = clip.skeleton
    assert sum(not e for e in sk.end_sites) == 31
    assert sk.names[0] == "Hips" and sk.parents[0] == -1
    assert sk.channels[0][:3] == ["Xposition", "Yposition", "Zposition"]
    assert any("zero-length" in w for w in clip.warnings)
    assert clip.duration == pytest.approx(4510 * 0.0083333)


def test_returned_arrays_are_copies():
    clip = osteon.example("walker")
    r = clip.rotations
    r[:] = 0
    assert np.abs(clip.rotations).sum() > 0
    before = clip.world_positions()
    p = clip.world_positions()
    p += 100
    np.testing.assert_array_equal(clip.world_positions(), before)
    off = clip.skeleton.offsets
    off[:] = 0
    assert np.abs(clip.skeleton.offsets).sum() > 0


def test_dtypes_and_shapes():
    clip = osteon.example("robot")
    assert clip.rotations.shape == (121, 6, 4) and clip.rotations.dtype == np.float32
    assert clip.translations.shape == (121, 6, 3)
    assert clip.world_matrices().shape == (121, 6, 4, 4)
    p64 = clip.world_positions(dtype=np.float64)
    assert p64.dtype == np.float64
    # Matrices apply to column vectors: m @ [0, 0, 0, 1] is the joint's position.
    m = clip.world_matrices()
    # Two f32 computations (matrices, quaternions): a few ulps apart.
    np.testing.assert_allclose(m[..., :3, 3], clip.world_positions(), rtol=2e-6, atol=1e-5)
    np.testing.assert_allclose(m[5, 1] @ np.array([0, 0, 0, 1.0]), np.append(clip.world_positions()[5, 1], 1), atol=1e-4)


def test_sampling_resampling_and_poses():
    clip = osteon.example("walker")
    f10 = clip.frame(10)
    s = clip.sample(10 * clip.frame_time)
    np.testing.assert_array_equal(f10.rotations, s.rotations)
    # A pose's positions come through matrices, a clip's through quaternions: f32
    # roundings apart, about 1e-7 of the walker's size.
    np.testing.assert_allclose(f10.world_positions(), clip.world_positions()[10], atol=1e-4)
    t = (10.5) * clip.frame_time
    at = clip.world_positions_at([t, 0.0])
    np.testing.assert_allclose(at[0], clip.sample(t).world_positions(), atol=1e-4)
    np.testing.assert_allclose(at[1], clip.world_positions()[0], atol=1e-5)
    # Halfway between two frames the root is halfway.
    np.testing.assert_allclose(at[0][0], (clip.world_positions()[10][0] + clip.world_positions()[11][0]) / 2, atol=1e-4)
    slow = clip.resample(30)
    assert slow.num_frames == 67 and slow.fps == pytest.approx(30)
    np.testing.assert_allclose(slow.world_positions()[5], clip.world_positions()[10], atol=1e-3)
    assert clip.trim(0.5, 1.0).num_frames == 31
    assert clip.scaled(0.01).skeleton.offsets[0, 1] == pytest.approx(0.95)
    looped = clip.world_positions_at([clip.duration + t], loop=True)
    np.testing.assert_allclose(looped[0], at[0], atol=1e-3)
    with pytest.raises(IndexError):
        clip.frame(clip.num_frames)


def test_pose_distance_against_numpy():
    clip = osteon.example("walker")
    a, b = clip.frame(0), clip.frame(20)
    want = ((a.world_positions().astype(np.float64) - b.world_positions()) ** 2).sum()
    assert osteon.pose_distance(a, b) == pytest.approx(want, rel=1e-5)
    robot = osteon.example("robot").frame(0)
    with pytest.raises(ValueError):
        osteon.pose_distance(a, robot)


def test_errors_carry_file_line_and_column(test_file):
    with pytest.raises(osteon.ParseError) as e:
        osteon.read_bvh(test_file("garbage_value.bvh"))
    assert isinstance(e.value, ValueError)
    assert (e.value.line, e.value.column) == (33, 5)
    assert e.value.file.endswith("garbage_value.bvh")
    assert "1.5x" in str(e.value)
    with pytest.raises(FileNotFoundError):
        osteon.read_bvh("/nonexistent/walk.bvh")
    with pytest.raises(osteon.ParseError):
        osteon.read_bvh(test_file("truncated.bvh"))
    assert osteon.read_bvh(test_file("truncated.bvh"), lenient=True).num_frames == 3
    with pytest.raises(osteon.ParseError):
        osteon.read_bvh(test_file("extra_frames.bvh"), strict=True)
    with pytest.raises(ValueError):
        osteon.read_bvh(test_file("lecture_arm.bvh"), positions="sideways")
    add = osteon.read_bvh(test_file("root_offset_positions.bvh"), positions="add")
    assert add.world_positions()[0, 0, 1] == pytest.approx(195)


def test_skeleton_queries_and_construction():
    sk = osteon.example("robot").skeleton
    assert len(sk) == 6
    assert sk.find("PinceBas") == 4 and sk.find("nope") is None
    assert sk.children(1) == [2, 4]
    assert sk.chain(3, 5) == [3, 2, 1, 4, 5]
    assert sk.dof(0) == (1, 0)
    assert sk.depth(3) == 3
    assert (0, 1) in sk.bones
    with pytest.raises(IndexError):
        sk.depth(6)
    made = osteon.Skeleton(["hips", "knee", "foot"], [-1, 0, 1], np.array([[0, 1, 0], [0, -0.5, 0], [0, -0.5, 0]]), end_sites=[False, False, True])
    frames = 3
    rot = np.tile(np.array([0, 0, 0, 1], np.float32), (frames, 3, 1))
    tr = np.tile(made.offsets, (frames, 1, 1))
    clip = osteon.Clip.from_arrays(made, 1 / 30, rot, tr)
    np.testing.assert_allclose(clip.world_positions()[0], [[0, 1, 0], [0, 0.5, 0], [0, 0, 0]], atol=1e-6)
    again = osteon.parse_bvh(clip.to_bvh())
    np.testing.assert_allclose(again.world_positions(), clip.world_positions(), atol=1e-5)


def test_array_arguments_are_checked():
    sk = osteon.example("robot").skeleton
    good_r = np.tile(np.array([0, 0, 0, 1], np.float32), (2, 6, 1))
    good_t = np.zeros((2, 6, 3), np.float32)
    with pytest.raises(ValueError, match=r"rotations must have shape \(F, 6, 4\)"):
        osteon.Clip.from_arrays(sk, 0.1, good_r[:, :5], good_t)
    with pytest.raises(TypeError, match="translations must be a float32 numpy array"):
        osteon.Clip.from_arrays(sk, 0.1, good_r, good_t.astype(np.int64))
    with pytest.raises(ValueError, match="frames"):
        osteon.Clip.from_arrays(sk, 0.1, good_r, good_t[:1])
    with pytest.raises(ValueError, match="frame time"):
        osteon.Clip.from_arrays(sk, 0.0, good_r, good_t)
    # float64 input is accepted and converted.
    assert osteon.Clip.from_arrays(sk, 0.1, good_r.astype(np.float64), good_t).num_frames == 2


def test_python_m_osteon_runs_the_command_line(test_file, tmp_path):
    run = lambda *a: subprocess.run([sys.executable, "-m", "osteon", *a], capture_output=True, text=True)
    r = run("info", str(test_file("lecture_arm.bvh")))
    assert r.returncode == 0, r.stderr
    assert "joints: 4 (+ 2 end sites)" in r.stdout
    r = run("validate", str(test_file("nan_value.bvh")))
    assert r.returncode == 1
    assert "nan_value.bvh:34:3" in r.stderr and "1 invalid" in r.stdout
    out = tmp_path / "w.bvh"
    assert run("example", "walker", str(out)).returncode == 0
    assert osteon.read_bvh(out).num_frames == 133
    assert run("nonsense").returncode == 2
    # The console script installed with the package runs the same command line.
    import shutil
    script = shutil.which("osteon", path=str(__import__("pathlib").Path(sys.executable).parent))
    assert script, "no osteon console script beside the interpreter"
    r = subprocess.run([script, "info", str(test_file("lecture_arm.bvh"))], capture_output=True, text=True)
    assert r.returncode == 0 and "joints: 4" in r.stdout, r.stderr


def test_help_explains():
    assert "Clip" in osteon.read_bvh.__doc__
    assert "(F, J, 3)" in osteon.Clip.world_positions.__doc__
    assert osteon.Clip.rotations.__doc__ and "copy" in osteon.Clip.rotations.__doc__
