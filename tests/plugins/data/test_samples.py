"""The samples' images: saved losslessly, the same pixels giving the same bytes."""

from __future__ import annotations

import cv2
import numpy as np

from step_plugins.data.samples import save_png


def test_a_saved_image_reads_back_pixel_for_pixel_and_its_bytes_repeat(tmp_path):
    rng = np.random.default_rng(0)
    image = rng.integers(0, 256, (48, 64, 4), dtype=np.uint8)  # RGBA: the alpha is dropped
    image[10:30, 5:40, :3] = (200, 120, 40)  # flat areas, as the maps have
    save_png(tmp_path / "a" / "x.png", image)
    save_png(tmp_path / "b" / "x.png", image)
    back = cv2.cvtColor(cv2.imread(str(tmp_path / "a" / "x.png"), cv2.IMREAD_UNCHANGED), cv2.COLOR_BGR2RGB)
    assert np.array_equal(back, image[..., :3])
    assert (tmp_path / "a" / "x.png").read_bytes() == (tmp_path / "b" / "x.png").read_bytes()
