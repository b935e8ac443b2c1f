"""What the machine offers for speed: bf16 support, the precision training defaults to, a device name."""

from __future__ import annotations

import platform

import torch

BF16_ISAS = ("amx_bf16", "avx512_bf16")
"""CPU instruction sets with bf16 arithmetic, best first (oneDNN runs bf16 convolutions on them)."""


def cpu_bf16() -> str | None:
    """The best bf16 instruction set of this CPU (:data:`BF16_ISAS`), or ``None``."""
    capabilities = torch.cpu.get_capabilities() if hasattr(torch.cpu, "get_capabilities") else {}
    return next((isa for isa in BF16_ISAS if capabilities.get(isa)), None)


def auto_precision(accelerator: str = "auto") -> str:
    """``bf16-mixed`` where the device computes in bf16 (CUDA with bf16, a CPU with AMX or
    AVX-512 BF16), else ``32-true``: what ``trainer.precision=auto`` trains with."""
    cuda = accelerator in ("cuda", "gpu") or (accelerator == "auto" and torch.cuda.is_available())
    if cuda:
        return "bf16-mixed" if torch.cuda.is_available() and torch.cuda.is_bf16_supported() else "32-true"
    return "bf16-mixed" if accelerator in ("auto", "cpu") and cpu_bf16() else "32-true"


def device_name(device: torch.device) -> str:
    """E.g. ``NVIDIA H100 80GB HBM3`` or ``AMD EPYC (x86_64, avx512_bf16)``."""
    if device.type == "cuda":
        return torch.cuda.get_device_name(device)
    capabilities = torch.cpu.get_capabilities() if hasattr(torch.cpu, "get_capabilities") else {}
    name = capabilities.get("cpu_name") or platform.processor() or "CPU"
    return f"{name} ({platform.machine()}, {cpu_bf16() or 'no bf16'})"


def resolve_device(name: str) -> torch.device:
    """``auto`` -> ``cuda`` when available, else ``cpu``; any other name as given."""
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(name)
