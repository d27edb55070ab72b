import numpy as np
import pytest

import mvbench
from mvbench.datasets.torch_adapter import gaussian_bev, torch_dataset
from mvbench.grid import WILDTRACK_GRID

from conftest import need_data


def test_gaussian_bev_peaks_at_each_person():
    g = WILDTRACK_GRID.coarsen(4)
    xy = np.array([[0.0, 0.0], [5.0, 20.0]])
    t = gaussian_bev(xy, g)
    for p in xy:
        cx, cy = g.xy_to_cell(p)
        assert t[cx, cy] == pytest.approx(1.0) and t[cx + 3, cy] < 0.2
    assert t.shape == (120, 360) and t.max() <= 1.0


def test_torch_dataset_items_on_real_multiviewx_images():
    torch = pytest.importorskip("torch")
    ds = mvbench.load_dataset(need_data("multiviewx_demo_v1"))
    tds = torch_dataset(ds, split="train", image_scale=0.25)
    item = tds[0]
    assert len(tds) == 9 and item["images"].shape == (6, 3, 270, 480)
    assert item["bev"].shape == (250, 160) and float(item["bev"].max()) == pytest.approx(1.0)
    assert len(item["boxes"]) == 6 and item["positions"].shape[1] == 2
    assert isinstance(item["images"], torch.Tensor)
