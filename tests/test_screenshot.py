"""The README's picture of the web viewer: the script's judge of a drawn scene, held to the
picture the README shows (made by `python -m analysis.screenshot`)."""

from pathlib import Path

import numpy as np

from analysis import screenshot

ROOT = Path(__file__).resolve().parents[1]


def _png(rgb: np.ndarray) -> bytes:
    import io

    import matplotlib.image as mpimg

    buf = io.BytesIO()
    mpimg.imsave(buf, rgb, format="png")
    return buf.getvalue()


def test_the_readme_shows_the_scene_not_the_splash():
    shot = ROOT / screenshot.DEFAULT_OUT
    assert f"({screenshot.DEFAULT_OUT.as_posix()})" in (ROOT / "README.md").read_text()
    assert screenshot.is_scene(shot)


def test_a_splash_or_a_blank_page_is_not_a_scene():
    blank = np.full((90, 160, 3), 30, dtype=np.uint8)
    splash = blank.copy()
    splash[30:60, 60:100] = (200, 200, 200)  # a logo on a dark page
    assert not screenshot.is_scene(_png(blank))
    assert not screenshot.is_scene(_png(splash))
    rng = np.random.default_rng(0)
    assert screenshot.is_scene(_png(rng.integers(0, 255, (90, 160, 3), dtype=np.uint8)))
