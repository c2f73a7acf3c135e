"""SceneTable: lookups over shared per-object tables equal the dense, scene-masked concatenation."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from fgc_sim.nets.scene_tables import SceneTable


def _objects(cells: tuple[int, int], seed: int = 0):
    gen = torch.Generator().manual_seed(seed)
    tables = [torch.rand(n, 5, *cells, generator=gen).half() for n in (3, 1, 4)]
    for t in tables:
        t[t < 0.5] = 0  # sparse, like the cleaned score tables
    masks = [torch.rand(t.shape, generator=gen) < 0.3 for t in tables]
    return tables, masks


@pytest.mark.parametrize("cells", [(12, 4), (3, 5)])  # whole bytes per row, and not
def test_lookups_equal_the_dense_masked_concatenation(cells):
    tables, masks = _objects(cells)
    dense = torch.cat([t.masked_fill(m, 0) for t, m in zip(tables, masks, strict=True)])
    table = SceneTable(tables, [np.packbits(m.numpy().reshape(-1)) for m in masks])
    assert table.shape == tuple(dense.shape) and len(table) == 8 and table.dtype == torch.float16
    assert torch.equal(table.dense(), dense)
    points = torch.tensor([[7, 0, 3], [3, 3, 5]])
    views = torch.tensor([[4], [0]])  # broadcast against the points, as the targets index
    assert torch.equal(table[points, views], dense[points, views])
    assert torch.equal(table.to("cpu")[points, views], dense[points, views])


def test_without_masks_the_tables_are_read_as_they_are():
    tables, _ = _objects((12, 4), seed=1)
    table = SceneTable(tables)
    assert torch.equal(table.dense(), torch.cat(tables))


def test_mismatched_tables_and_masks_are_refused():
    tables, masks = _objects((12, 4))
    with pytest.raises(ValueError, match="differ in"):
        SceneTable([tables[0], torch.zeros(2, 5, 3, 4).half()])
    with pytest.raises(ValueError, match="2 masks for 3"):
        SceneTable(tables, [np.packbits(m.numpy().reshape(-1)) for m in masks[:2]])
    with pytest.raises(ValueError, match="object 1: 1 mask bytes"):
        SceneTable(tables, [np.packbits(masks[0].numpy().reshape(-1)), np.zeros(1, np.uint8), np.zeros(30, np.uint8)])
