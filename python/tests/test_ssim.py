"""sdc.ssim against scikit-image's structural_similarity (where it is installed) on random and
structured images, and its argument checks."""
import numpy as np
import pytest

import sdc


def _images(seed, shape):
    r = np.random.default_rng(seed)
    a = (r.random(shape) * 255).astype(np.float32)
    y, x = np.mgrid[0:shape[0], 0:shape[1]]
    b = (128 + 100 * np.sin(0.3 * x) * np.cos(0.2 * y) + 20 * r.random(shape)).astype(np.float32)
    return a, b


@pytest.mark.parametrize("shape", [(11, 11), (17, 40), (64, 64), (100, 73)])
def test_matches_skimage(shape):
    metrics = pytest.importorskip("skimage.metrics", reason="scikit-image is not installed")
    a, b = _images(shape[0] * 1000 + shape[1], shape)
    for x, y in ((a, b), (b, b + 3 * np.float32(1.0)), (a, a * 0.7 + 20)):
        y = np.ascontiguousarray(y, dtype=np.float32)
        want = metrics.structural_similarity(x.astype(np.float64), y.astype(np.float64),
                                             gaussian_weights=True, sigma=1.5,
                                             use_sample_covariance=False, data_range=255)
        assert abs(sdc.ssim(x, y) - want) < 1e-9


def test_identity_rgb_and_errors():
    a, b = _images(1, (32, 48))
    assert sdc.ssim(a, a) == pytest.approx(1.0, abs=1e-12)
    rgb = np.stack([a, b, a], axis=2)
    assert sdc.ssim(rgb, rgb) == pytest.approx(1.0, abs=1e-12)
    assert sdc.ssim(a, b, threads=1) == sdc.ssim(a, b, threads=2)
    with pytest.raises(ValueError):
        sdc.ssim(a, b[:, :40])
    with pytest.raises(ValueError):
        sdc.ssim(a[:10], b[:10])
    with pytest.raises(ValueError):
        sdc.ssim(a, b, data_range=0)
    bad = a.copy()
    bad[3, 3] = np.nan
    with pytest.raises(ValueError):
        sdc.ssim(bad, b)
    with pytest.raises(ValueError):
        sdc.ssim(np.zeros((4, 4, 4)), np.zeros((4, 4, 4)))
