"""osteon.motion.MatchingDatabase from Python: the exact search against a numpy scan of
every row on every query of a test set, features that say what the capture does, and a
character steered by an array of velocities."""

import numpy as np
import pytest

import osteon

NAMES = ["walk_forward", "walk_and_turn_left", "run_forward", "idle"]


@pytest.fixture(scope="module")
def db(data_dir):
    clips = [osteon.read_bvh(data_dir / "bvh" / f"games105_{n}.bvh") for n in NAMES]
    return osteon.motion.MatchingDatabase(clips, mirror=True)


def test_query_equals_a_numpy_scan_on_every_query(db):
    f = db.features
    n = len(db)
    assert f.shape == (n, 27) and f.dtype == np.float32
    rng = np.random.default_rng(11)
    base = f[rng.integers(0, n, size=300)].astype(np.float64)
    noise = rng.normal(0.0, 1.0, size=base.shape) * np.where(np.arange(300) % 3 == 2, 2.0, 0.2)[:, None]
    queries = (base + noise).astype(np.float32)
    for k in (1, 5):
        idx, dist = db.query(queries, k=k)
        assert idx.shape == (300, k) and dist.shape == (300, k)
        d2 = ((f.astype(np.float64)[None, :, :] - queries.astype(np.float64)[:, None, :]) ** 2).sum(axis=2)
        order = np.argsort(d2, axis=1, kind="stable")[:, :k]
        want = np.sqrt(np.take_along_axis(d2, order, axis=1))
        np.testing.assert_allclose(dist, want, rtol=1e-4, atol=1e-5)
        # The same rows, except where two distances tie to float rounding.
        same = idx == order
        ties = np.abs(np.sqrt(np.take_along_axis(d2, idx, axis=1)) - want) < 1e-4
        assert np.all(same | ties)
    one_idx, one_dist = db.query(queries[0])
    assert one_idx.shape == (1,) and one_idx[0] == db.query(queries[:1])[0][0, 0]


def test_features_say_what_the_capture_does(db):
    raw = db.features * db.scale + db.mean
    clip0 = np.array([db.frame(i)[0] == 0 for i in range(len(db))])
    walk = raw[clip0]
    # A straight walk: a second on (trajectory at 60 frames: values 19, 20) ahead in +Z,
    # facing the same way (value 26 is the z of the facing), left foot at +X.
    assert np.median(walk[:, 20]) > 0.6
    assert np.all(walk[:, 26] > 0.95)
    assert np.all(walk[:, 0] > 0) and np.all(walk[:, 3] < 0)
    clip, frame = db.frame(len(db) - 1)
    assert clip == len(db.clips) - 1 and 0 <= frame < db.clips[clip].num_frames


def test_a_steered_character_goes_where_it_is_asked(db):
    fps = round(1 / db.frame_time)
    v = np.zeros((6 * fps, 3), np.float32)
    v[: 3 * fps] = (0.0, 0.0, 1.3)  # north
    v[3 * fps :] = (-1.3, 0.0, 0.0)  # then west: a turn to the right
    clip, switches = db.steer(v)
    assert clip.num_frames == 6 * fps and switches.dtype == np.int64 and len(switches) > 2
    root = clip.world_positions()[:, 0]
    go = root[3 * fps - 1] - root[2 * fps]
    assert go[2] > 0.6 and abs(go[0]) < 0.3 * go[2]
    go = root[-1] - root[5 * fps]
    assert go[0] < -0.6 and abs(go[2]) < 0.3 * -go[0]


def test_bad_arguments_are_clear_errors(db):
    with pytest.raises(ValueError, match="shape"):
        db.query(np.zeros(26, np.float32))
    with pytest.raises(ValueError, match="k must be"):
        db.query(np.zeros(27, np.float32), k=0)
    with pytest.raises(ValueError, match="finite"):
        db.query(np.full(27, np.nan, np.float32))
    with pytest.raises(IndexError):
        db.frame(len(db))
    with pytest.raises(ValueError, match="facings"):
        db.steer(np.zeros((5, 3), np.float32), facings=np.zeros(4, np.float32))
    with pytest.raises(ValueError, match="weights"):
        osteon.motion.MatchingDatabase(db.clips[:1], weights=(1, 1, -1, 1, 1))
