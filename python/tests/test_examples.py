"""The scripts in examples/ run and produce what they say."""

import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


def test_plot_joint_writes_a_png(tmp_path, data_dir):
    pytest.importorskip("matplotlib")
    out = tmp_path / "hand.png"
    r = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "plot_joint.py"), str(data_dir / "bvh" / "games105_walk_forward.bvh"),
         "--joint", "lWrist", "-o", str(out)],
        capture_output=True, text=True,
    )
    assert r.returncode == 0, r.stderr
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000


def test_plot_joint_on_the_built_in_walker(tmp_path):
    pytest.importorskip("matplotlib")
    out = tmp_path / "walker.png"
    r = subprocess.run([sys.executable, str(ROOT / "examples" / "plot_joint.py"), "-o", str(out)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert out.stat().st_size > 10_000
