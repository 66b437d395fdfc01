"""The documentation site as a reader sees it: its front page rendered in headless Chromium
is a page with text and the picture, not a blank one; and every built-in scenario has its
gallery page with a picture.

The site is the one the README's Documentation command builds (``docs/_build/html``; CI
builds it before the tests). Where it or Chromium is missing the tests are skipped, except
under CI, where that is a failure.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import matplotlib.image as mpimg
import numpy as np
import pytest

import swarmband
from swarmband.scenarios.loader import builtin_names

ROOT = Path(__file__).resolve().parent.parent
SITE = ROOT / "docs" / "_build" / "html"
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


def _need(what: str, ok: bool) -> None:
    if ok:
        return
    if os.environ.get("CI") == "true":
        pytest.fail(f"{what} is missing (CI builds the site and installs Chromium first)")
    pytest.skip(f"{what} is missing (README: Documentation)")


def _chromium(tmp_path: Path, *args: str) -> subprocess.CompletedProcess[str]:
    assert CHROMIUM is not None
    return subprocess.run(
        [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
         "--no-first-run", "--disable-background-networking", "--disable-component-update",
         "--disable-sync", f"--user-data-dir={tmp_path / 'profile'}", "--window-size=1280,900",
         *args, (SITE / "index.html").as_uri()],
        capture_output=True, text=True, timeout=120, check=False,
    )  # fmt: skip


def test_the_front_page_renders_with_its_text_and_picture(tmp_path: Path) -> None:
    _need("the built site (docs/_build/html)", (SITE / "index.html").exists())
    _need("Chromium", CHROMIUM is not None)
    dom = _chromium(tmp_path, "--dump-dom").stdout
    assert "swarmband" in dom and "Barnes, Fields" in dom, dom[:500]
    assert "tuned-ellipse-snapshots.png" in dom  # the picture
    assert "gallery/index.html" in dom  # the gallery is one click away
    shot = tmp_path / "front.png"
    _chromium(tmp_path, f"--screenshot={shot}")
    assert shot.exists(), "Chromium wrote no screenshot"
    px = mpimg.imread(shot)[..., :3]
    assert px.shape[0] >= 800 and px.shape[1] >= 1200
    ink = np.any(px < 0.9, axis=-1).mean()  # share of pixels that are not near white
    colours = np.unique((px * 15).astype(np.uint8).reshape(-1, 3), axis=0).shape[0]
    assert ink > 0.02, f"the front page is nearly blank ({ink:.1%} of it drawn)"
    assert colours > 20, f"the front page has {colours} colours: no picture"


def test_every_built_in_scenario_has_its_gallery_page_with_a_picture() -> None:
    _need("the built site (docs/_build/html)", (SITE / "index.html").exists())
    names = builtin_names()
    assert len(names) >= 19
    for name in names:
        page = SITE / "gallery" / f"{name}.html"
        assert page.exists(), f"no gallery page for {name}"
        text = re.sub(r"<[^>]+>", "", page.read_text())
        assert f"swarmband run {name} --out runs/{name}" in text, name  # the command
        assert "spacing_cv:" in text and "collisions:" in text, name  # its metrics
        gif = SITE / "_images" / f"sphx_glr_{name}_002.gif"
        assert gif.exists() and gif.stat().st_size > 10_000, f"{name}: no animation"
    assert swarmband.__version__ in (SITE / "index.html").read_text()
