"""Running mean/std input normaliser (the authors normalised inputs and clipped at 5 standard deviations).

Statistics are kept in float64 numpy (exact, order-independent sums) and mirrored into torch buffers
so the networks see ``clip((x - mean) / std, -clip, clip)`` without leaving torch.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn


class Normalizer(nn.Module):
    """Per-feature running normaliser; ``update`` from numpy rows, ``forward`` on tensors."""

    def __init__(self, dim: int, clip: float = 5.0, eps: float = 1e-2) -> None:
        super().__init__()
        self.clip, self.eps = clip, eps
        self.register_buffer("count", torch.zeros((), dtype=torch.float64))
        self.register_buffer("sum", torch.zeros(dim, dtype=torch.float64))
        self.register_buffer("sumsq", torch.zeros(dim, dtype=torch.float64))
        self.register_buffer("mean", torch.zeros(dim))
        self.register_buffer("std", torch.ones(dim))

    def update(self, rows: np.ndarray) -> None:
        """Add rows (n, dim) to the statistics and refresh mean/std."""
        rows = np.asarray(rows, dtype=np.float64).reshape(-1, self.sum.shape[0])
        self.count += rows.shape[0]
        self.sum += torch.from_numpy(rows.sum(0)).to(self.sum.device)
        self.sumsq += torch.from_numpy(np.square(rows).sum(0)).to(self.sum.device)
        mean = self.sum / self.count
        var = (self.sumsq / self.count - mean.square()).clamp_min(0.0)
        self.mean.copy_(mean.float())
        # eps on the std (not the variance) keeps constant features (e.g. a fixed z) from exploding
        self.std.copy_(var.sqrt().clamp_min(self.eps).float())

    def forward(self, x: torch.Tensor, cols: slice = slice(None)) -> torch.Tensor:
        """Normalised ``x``; ``cols``: the features ``x`` holds, when it is a column block of the input."""
        return ((x - self.mean[cols]) / self.std[cols]).clamp(-self.clip, self.clip)
