"""The map picture (``backends/picture.py``, Pillow and numpy): ticks, and what the PNG shows."""

from __future__ import annotations

import io

import numpy as np
from PIL import Image

from mperl_compiler.backends import picture


def test_ticks_are_round_and_inside_the_range():
    for lo, hi in ((-0.43, 0.91), (0.0, 1.0), (-2.2, 3.7), (0.401, 0.4013), (5.0, 5.0)):
        ticks = picture.nice_ticks(lo, hi)
        assert all(lo - 1e-12 <= t <= hi + 1e-12 for t in ticks)
        assert 1 <= len(ticks) <= 8
        if len(ticks) > 1:
            steps = np.diff(ticks)
            assert np.allclose(steps, steps[0])
            mantissa = steps[0] / 10 ** np.floor(np.log10(steps[0]))
            assert any(abs(mantissa - m) < 1e-6 for m in (1, 2, 2.5, 5))
    assert picture.nice_ticks(0.0, 1.0) == [0.0, 0.2, 0.4, 0.6, 0.8, 1.0]


def _map(points, msv, planar: bool) -> dict:
    smap = {
        "points": points,
        "msv": msv,
        "threshold": 0.05,
        "cells": len(points),
        "refined": 0,
        "collision_free": [True] * len(points),
    }
    if planar:
        smap.update(planar=True, axes=[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    return smap


def _pixels(png: bytes) -> np.ndarray:
    image = Image.open(io.BytesIO(png))
    assert image.size == (picture.WIDTH, picture.HEIGHT)
    return np.asarray(image.convert("RGB"), dtype=int)


def _near(pixels: np.ndarray, colour, tolerance: int = 40) -> np.ndarray:
    """Where a pixel is close to ``colour`` blended at the dots' opacity over white."""
    target = picture.ALPHA * np.array(colour) + (1 - picture.ALPHA) * 255
    return np.all(np.abs(pixels - target) < tolerance, axis=2)


def test_a_planar_map_puts_a_red_dot_where_the_singular_point_is():
    # A well-conditioned point at the left, a near-singular one at the right, one unreachable.
    points = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.5, 0.8, 0.0]]
    pixels = _pixels(picture.render(_map(points, [1.0, 0.01, None], True), "test"))
    red, blue = _near(pixels, picture.RED), _near(pixels, picture.BLUE)
    assert red.any() and blue.any()
    red_x = np.nonzero(red)[1]
    blue_x = np.nonzero(blue)[1]
    # The legend holds a small dot of each colour too (upper right): the plot's own dots
    # are the biggest clusters; the blue one is left of the red one.
    assert np.median(blue_x) < np.median(red_x)
    assert blue.sum() > red.sum()  # its area grows with the minimum singular value


def test_a_spatial_map_draws_every_reachable_point():
    rng = np.random.default_rng(3)
    points = rng.uniform(-0.3, 0.3, (40, 3)).tolist()
    pixels = _pixels(picture.render(_map(points, [0.5] * 40, False), "cloud"))
    assert _near(pixels, picture.BLUE).sum() > 40 * 20  # dots of ~60 px each, overlapping
    assert not _near(pixels, picture.RED).any()
