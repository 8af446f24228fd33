"""osteon.dataset: a corpus of a few hundred files made from the real data (copies,
resampled, renamed and scaled variants, broken files) built in one process and on a
Dask LocalCluster (the same bytes, a worker killed midway included), read back with
zarr, xarray and pandas, and checked against independent computations."""

import hashlib
import os
import pathlib
import shutil
import signal
import subprocess
import sys

import numpy as np
import pytest

import osteon

zarr = pytest.importorskip("zarr")


def make_corpus(data_dir, root, copies=30):
    """~200 files: each games105 capture under many names (repeated content), resampled
    to 5 rates, joints renamed (another skeleton), scaled to centimetres, two glTF
    characters, the CMU capture twice, and broken files."""
    root.mkdir(parents=True, exist_ok=True)
    names = ["games105_walk_forward", "games105_run_forward", "games105_idle",
             "games105_walk_and_turn_left"]
    for n in names:
        src = data_dir / "bvh" / f"{n}.bvh"
        text = src.read_text()
        for k in range(copies):
            d = root / f"subject{k % 7}" / f"{n}_take{k}.bvh"
            d.parent.mkdir(exist_ok=True)
            shutil.copy(src, d)
        clip = osteon.read_bvh(str(src))
        (root / "resampled").mkdir(exist_ok=True)
        for fps in (24, 25, 30, 50, 120):
            clip.resample(fps).write_bvh(str(root / "resampled" / f"{n}_{fps}.bvh"))
        (root / "renamed").mkdir(exist_ok=True)
        (root / "renamed" / f"{n}.bvh").write_text(text.replace("Left", "L_").replace("Right", "R_"))
        clip.scaled(100.0).write_bvh(str(root / "resampled" / f"{n}_cm.bvh"))
    shutil.copy(data_dir / "bvh" / "cmu_01_03.bvh", root / "cmu_01_03.bvh")
    shutil.copy(data_dir / "bvh" / "cmu_01_03.bvh", root / "subject0" / "cmu_again.bvh")
    for m in ("Fox.glb", "RobotExpressive.glb"):
        shutil.copy(data_dir / "mesh" / m, root / m)
    broken = root / "broken"
    broken.mkdir(exist_ok=True)
    walk = (data_dir / "bvh" / "games105_walk_forward.bvh").read_text()
    (broken / "truncated.bvh").write_text(walk[: len(walk) // 2])
    (broken / "garbage.bvh").write_text("HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 nan?\n}\n")
    (broken / "empty.bvh").write_text("")
    (broken / "not_a.glb").write_bytes(b"glTF\x02\x00\x00\x00junk")
    return root


@pytest.fixture(scope="module")
def corpus(data_dir, tmp_path_factory):
    return make_corpus(data_dir, tmp_path_factory.mktemp("corpus"))


def tree(path):
    out = {}
    for dirpath, _, files in os.walk(path):
        for f in files:
            p = os.path.join(dirpath, f)
            out[os.path.relpath(p, path)] = hashlib.sha256(open(p, "rb").read()).hexdigest()
    return out


OPTS = dict(fps=30, window=32, stride=16, chunk_frames=512)


def test_one_process_and_a_local_cluster_give_the_same_bytes(corpus, tmp_path):
    from distributed import Client, LocalCluster

    files = osteon.dataset.files(corpus)
    assert len(files) >= 150
    here = osteon.dataset.build(corpus, tmp_path / "here.zarr", **OPTS)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        with Client(cluster) as client:
            there = osteon.dataset.build(corpus, tmp_path / "there.zarr", client=client,
                                         chunks_per_task=2, **OPTS)
        # A scheduler's address is taken too.
        addr = osteon.dataset.build([corpus / "renamed"], tmp_path / "addr.zarr",
                                    client=cluster.scheduler_address, **OPTS)
    alone = osteon.dataset.build([corpus / "renamed"], tmp_path / "alone.zarr", **OPTS)
    assert here == there and addr == alone
    assert tree(tmp_path / "here.zarr") == tree(tmp_path / "there.zarr")
    assert tree(tmp_path / "addr.zarr") == tree(tmp_path / "alone.zarr")
    # What the corpus holds: every copy stored once, failures listed where they are.
    m = osteon.dataset.open(tmp_path / "here.zarr").manifest
    assert len(m) >= len(files)
    assert here["failed"] == 4 and (m.status == "failed").sum() == 4
    skipped = m[m.status == "skipped"]
    assert len(skipped) == here["skipped"] >= 4 * 29 + 1
    assert skipped.error.str.contains("the same content as").all()
    bad = m[m.file.str.endswith("garbage.bvh")].iloc[0]
    assert (bad.line, bad.column) == (4, 14), bad
    cut = m[m.file.str.endswith("truncated.bvh")].iloc[0]
    assert cut.status == "failed" and cut.line > 10 and "frame" in cut.error
    assert (m[m.status == "ok"].fps == 30).all()
    # Groups: games105 walk rig, its run (other offsets), renamed joints (two), cm (two),
    # CMU, fox, robot.
    data = osteon.dataset.open(tmp_path / "here.zarr")
    assert len(data.group_ids) == here["groups"] >= 6


def test_a_worker_killed_midway_leaves_a_complete_store(corpus, tmp_path):
    from distributed import Client, LocalCluster

    sub = [corpus / "subject0", corpus / "subject1", corpus / "resampled"]
    osteon.dataset.build(sub, tmp_path / "ref.zarr", **OPTS)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        with Client(cluster) as client:
            pids = client.run(os.getpid)
            killed = []

            def kill_one():
                # Called when the first write task is done, the others running or
                # waiting: one worker dies with its share.
                victim = sorted(pids)[0]
                os.kill(pids[victim], signal.SIGKILL)
                killed.append(victim)

            s = osteon.dataset.build(sub, tmp_path / "killed.zarr", client=client,
                                     chunks_per_task=1, _midway=kill_one, **OPTS)
            assert killed
    assert s["clips"] > 0
    assert tree(tmp_path / "ref.zarr") == tree(tmp_path / "killed.zarr")


def test_arrays_against_the_core_and_numpy(corpus, tmp_path, data_dir):
    out = tmp_path / "d.zarr"
    osteon.dataset.build([data_dir / "bvh"], out, features="all")
    data = osteon.dataset.open(out)
    m = data.manifest
    row = m[m.file.str.endswith("games105_walk_forward.bvh")].iloc[0]
    g = data.groups[row.group]
    c = int(row["clip"])
    clip = osteon.read_bvh(row.file)
    assert g.joints == clip.skeleton.names
    # Positions: the core's world positions.
    np.testing.assert_allclose(g.clip(c, "positions_world"), clip.world_positions(), atol=1e-5)
    # 6D back to rotations by Gram-Schmidt: the quaternions' matrices within 1e-6.
    r6 = g.clip(c, "rot6d").astype(np.float64)
    a, b = r6[..., :3], r6[..., 3:]
    x = a / np.linalg.norm(a, axis=-1, keepdims=True)
    y = b - x * (x * b).sum(-1, keepdims=True)
    y /= np.linalg.norm(y, axis=-1, keepdims=True)
    z = np.cross(x, y)
    q = g.clip(c, "quaternions").astype(np.float64)
    qx, qy, qz, qw = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    want = np.stack([
        np.stack([1 - 2 * (qy**2 + qz**2), 2 * (qx * qy + qw * qz), 2 * (qx * qz - qw * qy)], -1),
        np.stack([2 * (qx * qy - qw * qz), 1 - 2 * (qx**2 + qz**2), 2 * (qy * qz + qw * qx)], -1),
        np.stack([2 * (qx * qz + qw * qy), 2 * (qy * qz - qw * qx), 1 - 2 * (qx**2 + qy**2)], -1),
    ], -2)  # want[..., k, :] = column k
    for k, col in enumerate((x, y, z)):
        assert np.abs(col - want[..., k, :]).max() < 1e-6
    # Matrices hold rows: column k of R is matrices[..., :, k].
    mats = g.clip(c, "matrices").astype(np.float64)
    assert np.abs(np.swapaxes(mats, -1, -2) - want).max() < 1e-6
    # Hemisphere continuity.
    assert ((q[1:] * q[:-1]).sum(-1) >= 0).all()
    # Velocities: central differences of the positions.
    p = g.clip(c, "positions_world").astype(np.float64)
    v = g.clip(c, "velocities")
    np.testing.assert_allclose(v[1:-1], (p[2:] - p[:-2]) / (2 * clip.frame_time), atol=2e-3)
    # Statistics over every frame of the group.
    allp = np.asarray(g["positions_local"][:], dtype=np.float64)
    mean, std = g.stats("positions_local")
    np.testing.assert_allclose(mean, allp.mean(0), rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(std, allp.std(0), rtol=1e-9, atol=1e-9)


def test_readers_zarr_xarray_pandas(corpus, tmp_path):
    xr = pytest.importorskip("xarray")
    out = tmp_path / "r.zarr"
    osteon.dataset.build([corpus / "subject2", corpus / "Fox.glb"], out, **OPTS)
    root = zarr.open_group(str(out), mode="r")
    gid = root.attrs["groups"][0]
    z = root["groups"][gid]
    assert z["quaternions"].shape[1:] == (len(z.attrs["joints"]), 4)
    assert z["offsets"].dtype == np.int64 and z["offsets"][0] == 0
    assert z["offsets"][-1] == z["quaternions"].shape[0]
    assert z["contacts"].dtype == np.uint8
    ds = xr.open_zarr(str(out), group=f"groups/{gid}", consolidated=False)
    assert ds["rot6d"].dims == ("frame", "joint", "sixd")
    assert ds["root"].dims == ("frame", "trajectory")
    assert ds["offsets"].dtype == np.int64
    np.testing.assert_array_equal(ds["contacts"].values, z["contacts"][:])
    m = osteon.dataset.open(out).manifest
    assert set(m.columns) >= {"file", "hash", "group", "clip", "frames", "fps", "scale",
                              "status", "error", "line", "column"}
    fox = m[m.file.str.endswith("Fox.glb")]
    assert list(fox.animation) == ["Survey", "Walk", "Run"]


def test_batches_of_windows(corpus, tmp_path):
    out = tmp_path / "w.zarr"
    osteon.dataset.build([corpus / "subject3"], out, **OPTS)
    data = osteon.dataset.open(out)
    g = data.groups[data.group_ids[0]]
    seen = 0
    for batch in data.batches(batch_size=8, seed=1, normalize=True):
        B = len(batch["start"])
        assert batch["rot6d"].shape == (B, 32, len(g.joints), 6)
        assert batch["contacts"].shape == (B, 32, 2)
        # Each window lies inside one clip.
        c = batch["clip"]
        assert (batch["start"] >= g.offsets[c]).all()
        assert (batch["start"] + 32 <= g.offsets[c + 1]).all()
        seen += B
    assert seen == len(g.windows)
    # Normalised over the whole group: mean ~0 where the spread is not 0.
    full = next(data.batches(batch_size=len(g.windows), shuffle=False, normalize=True,
                             features=["positions_world"]))
    x = full["positions_world"].reshape(-1, len(g.joints), 3)
    assert np.abs(x.mean(0)).max() < 0.3


def test_torch_dataset_when_torch_is_installed(corpus, tmp_path):
    torch = pytest.importorskip("torch")
    out = tmp_path / "t.zarr"
    osteon.dataset.build([corpus / "subject4"], out, **OPTS)
    ds = osteon.dataset.open(out).torch_dataset(features=["rot6d"])
    item = ds[0]
    assert isinstance(item["rot6d"], torch.Tensor) and item["rot6d"].shape[0] == 32


def test_the_command_line_on_a_local_cluster(corpus, tmp_path):
    env = dict(os.environ, OSTEON_PYTHON=sys.executable)
    cmd = [sys.executable, "-m", "osteon", "dataset", str(corpus / "renamed"),
           str(corpus / "broken"), "--fps", "30", "--quiet"]
    a = subprocess.run(cmd + ["-o", str(tmp_path / "t.zarr")], env=env,
                       capture_output=True, text=True)
    b = subprocess.run(cmd + ["-o", str(tmp_path / "p.zarr"), "--scheduler", "processes"],
                       env=env, capture_output=True, text=True)
    assert a.returncode == 0 and b.returncode == 0, (a.stderr, b.stderr)
    assert "garbage.bvh:4:14" in a.stderr and "garbage.bvh:4:14" in b.stderr, b.stderr
    assert tree(tmp_path / "t.zarr") == tree(tmp_path / "p.zarr")
