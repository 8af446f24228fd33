"""Shared fixtures: the real data folder and the project's own test files."""

import os
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


def _data_dir():
    d = pathlib.Path(os.environ.get("OSTEON_DATA", "../shared/data"))
    if not d.is_absolute():
        d = ROOT / d
    return d


@pytest.fixture(scope="session")
def data_dir():
    d = _data_dir()
    if not d.is_dir():
        if os.environ.get("CI") == "true":
            pytest.fail(f"real data folder {d} is missing and CI=true")
        pytest.skip(f"real data folder {d} not found (set OSTEON_DATA)")
    return d


@pytest.fixture(scope="session")
def bvh_files(data_dir):
    files = sorted((data_dir / "bvh").glob("*.bvh"))
    assert files, "no BVH files in the real data"
    return files


@pytest.fixture
def test_file():
    return lambda name: ROOT / "tests" / "data" / name
