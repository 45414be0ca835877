"""Where the networks live: ``--device auto|cpu|cuda[:N]``.

Networks, optimiser state, replay batches and relabeling's critic calls go to the device; environments
step on the CPU and each batch crosses once (one transfer per batch, not per row or per env step).
"""

from __future__ import annotations

import torch

from pear.errors import UsageError

CHOICES = ("auto", "cpu", "cuda")


def resolve_device(name: str = "auto") -> torch.device:
    """``auto``: CUDA when torch sees a GPU, else the CPU; ``cuda`` without one is a usage error."""
    base = name.split(":", 1)[0]
    if base not in CHOICES:
        raise UsageError(f"--device must be one of {', '.join(CHOICES)} (or cuda:N), got {name!r}")
    if base == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if base == "cuda" and not torch.cuda.is_available():
        raise UsageError(f"--device {name}: torch sees no CUDA device (torch {torch.__version__}, "
                         f"CUDA build {torch.version.cuda or 'none'}); install a CUDA build of torch or use --device cpu")
    try:
        device = torch.device(name)
        if device.type == "cuda" and device.index is not None and device.index >= torch.cuda.device_count():
            raise UsageError(f"--device {name}: only {torch.cuda.device_count()} CUDA device(s)")
    except RuntimeError as exc:
        raise UsageError(f"--device {name}: {exc}") from None
    return device


def bf16_native(device: torch.device) -> bool:
    """Whether bf16 autocast pays off on ``device``: CPUs with AMX/AVX512-BF16, GPUs that support bf16."""
    if device.type == "cuda":
        return bool(torch.cuda.is_bf16_supported())
    from pear.learn.sac import native_bf16
    return native_bf16()


def describe(device: torch.device) -> str:
    """The device in words, for provenance: the GPU's name, or "cpu"."""
    if device.type == "cuda":
        return f"cuda:{device.index or 0} ({torch.cuda.get_device_name(device)})"
    return "cpu"
