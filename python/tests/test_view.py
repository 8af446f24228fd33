"""osteon.view: the browser viewer from Python (a screenshot, which needs Chromium)."""

import os
import shutil
import struct

import pytest

import osteon


def _chromium():
    found = os.environ.get("OSTEON_CHROMIUM") or shutil.which("chromium")
    if not found:
        if os.environ.get("CI") == "true":
            pytest.fail("CI=true and no Chromium for the viewer's screenshot")
        pytest.skip("no Chromium: osteon.view cannot take a screenshot here")
    return found


def test_view_screenshot_of_a_bvh(tmp_path):
    _chromium()
    bvh = tmp_path / "walker.bvh"
    osteon.example("walker").write_bvh(str(bvh))
    out = tmp_path / "walker.png"
    osteon.view(bvh, screenshot=out, time=0.5, size=(320, 200), method="side")
    head = out.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n"
    assert struct.unpack(">II", head[16:24]) == (320, 200)


def test_view_of_a_missing_file_raises(tmp_path):
    with pytest.raises(RuntimeError, match="exit code 1"):
        osteon.view(tmp_path / "nothing.bvh", screenshot=tmp_path / "x.png")
    assert not (tmp_path / "x.png").exists()
