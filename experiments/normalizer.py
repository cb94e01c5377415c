"""Running observation normaliser (OmniSafe's `Normalizer`: Welford/Chan batch update of the
mean and variance, output clipped to ±clip)."""
from __future__ import annotations

import torch


class RunningNormalizer:
    def __init__(self, size: int, clip: float = 5.0, eps: float = 1e-8):
        self.mean = torch.zeros(size, dtype=torch.float64)
        self.m2 = torch.zeros(size, dtype=torch.float64)
        self.count = 0
        self.clip = float(clip)
        self.eps = eps

    def update(self, x: torch.Tensor) -> None:
        """Chan et al.'s parallel update with a batch (rows are samples)."""
        x = x.to(torch.float64).reshape(-1, self.mean.numel())
        n = x.shape[0]
        if n == 0:
            return
        bmean = x.mean(0)
        bm2 = ((x - bmean) ** 2).sum(0)
        tot = self.count + n
        delta = bmean - self.mean
        self.mean = self.mean + delta * (n / tot)
        self.m2 = self.m2 + bm2 + delta ** 2 * (self.count * n / tot)
        self.count = tot

    @property
    def std(self) -> torch.Tensor:
        if self.count < 2:
            return torch.ones_like(self.mean)
        return torch.sqrt(self.m2 / self.count + self.eps)

    def __call__(self, x: torch.Tensor) -> torch.Tensor:
        y = (x.to(torch.float64) - self.mean) / self.std
        return y.clamp(-self.clip, self.clip).to(torch.float32)

    def state_dict(self) -> dict:
        return {"mean": self.mean.clone(), "m2": self.m2.clone(), "count": self.count,
                "clip": self.clip}

    def load_state_dict(self, d: dict) -> None:
        self.mean, self.m2 = d["mean"].clone(), d["m2"].clone()
        self.count, self.clip = int(d["count"]), float(d["clip"])
