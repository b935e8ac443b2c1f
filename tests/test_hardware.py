"""What the machine offers: bf16 support and the precision training defaults to."""

import torch

from duvio import hardware


def test_auto_precision_is_bf16_only_where_the_device_computes_in_bf16(monkeypatch):
    from duvio.config import TrainerConfig
    from duvio.training.fit import trainer_kwargs

    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    monkeypatch.setattr(hardware, "cpu_bf16", lambda: "avx512_bf16")
    assert hardware.auto_precision("auto") == hardware.auto_precision("cpu") == "bf16-mixed"
    assert trainer_kwargs(TrainerConfig())["precision"] == "bf16-mixed"
    assert trainer_kwargs(TrainerConfig(precision="16-mixed"))["precision"] == "16-mixed"
    monkeypatch.setattr(hardware, "cpu_bf16", lambda: None)
    assert hardware.auto_precision("cpu") == "32-true" and trainer_kwargs(TrainerConfig())["precision"] == "32-true"
    assert hardware.auto_precision("cuda") == "32-true"  # asked for CUDA where there is none: no bf16 claimed


def test_cpu_bf16_names_the_best_instruction_set(monkeypatch):
    monkeypatch.setattr(torch.cpu, "get_capabilities", lambda: {"amx_bf16": True, "avx512_bf16": True, "cpu_name": "X"})
    assert hardware.cpu_bf16() == "amx_bf16" and "amx_bf16" in hardware.device_name(torch.device("cpu"))
    monkeypatch.setattr(torch.cpu, "get_capabilities", lambda: {"avx512_bf16": False})
    assert hardware.cpu_bf16() is None and "no bf16" in hardware.device_name(torch.device("cpu"))


def test_auto_resolves_to_cuda_only_where_cuda_is_there(monkeypatch):
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    assert hardware.resolve_device("auto") == torch.device("cpu")
    monkeypatch.setattr(torch.cuda, "is_available", lambda: True)
    assert hardware.resolve_device("auto") == torch.device("cuda")
    assert hardware.resolve_device("cpu") == torch.device("cpu") and hardware.resolve_device("cuda:1") == torch.device("cuda", 1)
