"""A scene's (M, V, A, D) label table, assembled at lookup from per-object tables shared by every scene.

Why: training keeps every scene's labels in memory, and a dense cleaned score table plus a
width table is about 18 MB per scene of ``data/sim-real`` in half precision (4.4 GB for 240
scenes, 17 GB for 960). What differs between two scenes holding the same object is only
which cells collide with the scene (table, neighbours): a bit per cell. A ``SceneTable``
keeps each object's table once (shared) and the scene's collision bits packed, and answers
the only lookup the targets make, ``table[point_index, view_index] -> (..., A, D)``, with
exactly the values the dense table holds (colliding cells read 0). Measured on 12 scenes of
``data/sim-real``: 0.9 MB per scene, plus about 4.6 MB per distinct object, once.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
from torch import Tensor

#: ``(256, 8)`` bool: the bits of each byte value in ``np.packbits`` order (most significant first).
_BYTE_BITS = torch.from_numpy(np.unpackbits(np.arange(256, dtype=np.uint8)[:, None], axis=1).astype(bool))


class SceneTable:
    """``(M, V, A, D)`` lookups over objects' shared tables, optionally zeroed by packed scene bits.

    ``tables[k]`` is object k's ``(Np_k, V, A, D)`` table (shared, not copied); the scene's
    points are the objects' points concatenated in order. ``masks[k]``, where given, is
    ``np.packbits`` of object k's ``(Np_k, V, A, D)`` bool grid (C order): set cells read 0.
    """

    def __init__(self, tables: Sequence[Tensor], masks: Sequence[np.ndarray | Tensor] | None = None):
        if not tables:
            raise ValueError("a SceneTable needs at least one object table")
        cells = tables[0].shape[1:]
        if any(t.shape[1:] != cells for t in tables):
            raise ValueError(f"object tables differ in (V, A, D): {[tuple(t.shape[1:]) for t in tables]}")
        if masks is not None and len(masks) != len(tables):
            raise ValueError(f"{len(masks)} masks for {len(tables)} object tables")
        self.tables = list(tables)
        sizes = torch.tensor([len(t) for t in tables])
        self.offsets = torch.cumsum(sizes, 0) - sizes  # first scene point of each object
        self.masks = None
        if masks is not None:
            self.masks = [torch.as_tensor(np.asarray(m, dtype=np.uint8)) for m in masks]
            for k, (m, t) in enumerate(zip(self.masks, self.tables, strict=True)):
                if m.numel() != -(-t.numel() // 8):
                    raise ValueError(f"object {k}: {m.numel()} mask bytes for a table of {t.numel()} cells")
        self.owner = torch.repeat_interleave(torch.arange(len(tables)), sizes)  # (M,) object of each point

    @property
    def shape(self) -> tuple[int, ...]:
        return (int(self.owner.numel()), *self.tables[0].shape[1:])

    @property
    def dtype(self) -> torch.dtype:
        return self.tables[0].dtype

    @property
    def device(self) -> torch.device:
        return self.tables[0].device

    def __len__(self) -> int:
        return self.shape[0]

    def to(self, device: torch.device | str) -> SceneTable:
        moved = SceneTable.__new__(SceneTable)
        moved.tables = [t.to(device) for t in self.tables]
        moved.masks = None if self.masks is None else [m.to(device) for m in self.masks]
        moved.offsets, moved.owner = self.offsets.to(device), self.owner.to(device)
        return moved

    def __getitem__(self, key: tuple[Tensor, Tensor]) -> Tensor:
        """``table[points, views]``: index tensors broadcast together; returns ``(*shape, A, D)``."""
        points, views = torch.broadcast_tensors(*(torch.as_tensor(k, device=self.device) for k in key))
        flat_p, flat_v = points.reshape(-1).long(), views.reshape(-1).long()
        cell_shape = self.tables[0].shape[2:]
        cells = int(np.prod(cell_shape))
        num_view = self.tables[0].shape[1]
        out = torch.zeros((flat_p.numel(), cells), dtype=self.dtype, device=self.device)
        owner = self.owner[flat_p]
        for k, table in enumerate(self.tables):
            sel = torch.nonzero(owner == k)[:, 0]
            if not len(sel):
                continue
            row = (flat_p[sel] - self.offsets[k]) * num_view + flat_v[sel]  # (point, view) of object k
            values = table.reshape(-1, cells).index_select(0, row)
            if self.masks is not None:  # only rows with a grasp can lose one (most rows are all zero)
                some = torch.nonzero(values.ne(0).any(dim=1))[:, 0]
                if len(some):
                    hit = self._mask_bits(self.masks[k], row[some], cells)
                    values[some] = values[some].masked_fill(hit, 0)
            out.index_copy_(0, sel, values)
        return out.reshape(*points.shape, *cell_shape)

    def _mask_bits(self, packed: Tensor, row: Tensor, cells: int) -> Tensor:
        """``(len(row), cells)`` bool: the packed bits of each (point, view) row's cells."""
        if cells % 8 == 0:  # each row's bits are whole bytes (48 cells: 6 bytes)
            width = cells // 8
            data = packed[row[:, None] * width + torch.arange(width, device=packed.device)]  # (n, width)
            return _BYTE_BITS.to(packed.device)[data.long()].reshape(len(row), cells)
        bit = row[:, None] * cells + torch.arange(cells, device=packed.device)
        return ((packed[bit >> 3] >> (7 - (bit & 7)).to(torch.uint8)) & 1).bool()

    def dense(self) -> Tensor:
        """The full ``(M, V, A, D)`` table (tests, small scenes)."""
        m, v = self.shape[:2]
        return self[torch.arange(m)[:, None], torch.arange(v)[None, :]]


__all__ = ["SceneTable"]
