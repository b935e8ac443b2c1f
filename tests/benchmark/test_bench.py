"""duvio-bench: its optimised paths, every part on a tiny input, the resource monitor, the table."""

import json

import pytest
import torch
from torch import nn

from duvio import hardware
from duvio.benchmark.training import DEFAULT, PLAIN, follow_path
from duvio.models.dropout import ByteDropout


def test_the_plain_path_swaps_in_torch_dropout_and_the_contiguous_layout():
    from duvio.config import ModelConfig
    from duvio.models.vio import DUVIONet

    net = DUVIONet(ModelConfig(encoder_channels=[4] * 9, visual_dim=8, inertial_channels=[4, 4, 4],
                               inertial_dim=8, lstm_hidden=8, head_hidden=8), (64, 32))
    assert net.visual.conv1[0].weight.is_contiguous(memory_format=torch.channels_last)
    follow_path(net, DEFAULT)
    assert sum(isinstance(m, ByteDropout) for m in net.modules()) == 9
    follow_path(net, PLAIN)
    assert not any(isinstance(m, ByteDropout) for m in net.modules())
    assert sum(type(m) is nn.Dropout for m in net.visual.modules()) == 9
    assert net.memory_format == torch.contiguous_format and net.visual.conv1[0].weight.is_contiguous()
    assert [m.p for m in net.visual.modules() if isinstance(m, nn.Dropout)] == [0.2] * 8 + [0.5]


def test_bench_measures_every_part_on_a_tiny_input(tiny_dataset, capsys):
    from duvio.cli import bench

    argv = ["--json", "--parts", *bench.PARTS, "--size", "64", "32", "--quickstart-size", "32", "16", "--batch-size", "1",
            "--quickstart-batch-size", "2", "--dehazer-batch-size", "2", "--warmup", "0", "--repeats", "1", "--stream-frames", "3",
            "--root", str(tiny_dataset[0]), "--sequences", "1", "--data-batch-size", "2", "--data-batches", "2", "--workers", "0",
            "--backbones", "mobilenet_v2", "vgg16", "--matmul-size", "64", "--hardware-frames", "4"]
    assert bench.main(argv) == 0
    report = json.loads(capsys.readouterr().out)
    for key in ("pose_train_windows_per_s_plain", "pose_train_windows_per_s_default", "pose_train_windows_per_s_bf16",
                "pose_train_windows_per_s_bf16_channels_last", "pose_train_windows_per_s_plain_quickstart",
                "pose_train_windows_per_s_default_quickstart", "dehazer_train_frames_per_s", "data_windows_per_s",
                "stream_latency_ms_uvio", "stream_latency_ms_duvio_mobilenet_v2", "stream_latency_ms_duvio_vgg16", "peak_rss_mb",
                "matmul_tflops_fp32", "pose_train_windows_per_s_default_compiled"):
        assert report[key] > 0, key
    native_bf16 = hardware.auto_precision("cpu") == "bf16-mixed"
    assert report["matmul_tflops_bf16"] > 0 if native_bf16 else report["matmul_tflops_bf16"].startswith("skipped")
    assert report["pose_train_speedup"] == pytest.approx(report["pose_train_windows_per_s_default"] / report["pose_train_windows_per_s_plain"])
    assert report["pose_train_speedup_quickstart"] == pytest.approx(
        report["pose_train_windows_per_s_default_quickstart"] / report["pose_train_windows_per_s_plain_quickstart"])
    assert report["data_over_step_ratio"] == pytest.approx(report["data_windows_per_s"] / report["pose_train_windows_per_s_default"])
    fastest = min(("mobilenet_v2", "vgg16"), key=lambda b: report[f"stream_latency_ms_duvio_{b}"])
    assert report["stream_backbone"] == fastest and report["stream_latency_ms_duvio"] == report[f"stream_latency_ms_duvio_{fastest}"]
    assert report["torch_threads"] == torch.get_num_threads() and report["device"] == hardware.device_name(torch.device("cpu"))
    assert report["pose_size"] == "64x32" and report["pose_batch_size"] == 1
    assert report["hardware_frames"] == 2  # 4 streamed, the first two (warm-up + the first pair) not measured
    for model in ("uvio", "duvio"):
        assert report[f"hardware_{model}_ms_per_frame"] > 0 and report[f"hardware_{model}_wall_s"] > 0
        assert report[f"hardware_{model}_cpu_time_s"] > 0 and 0 < report[f"hardware_{model}_cpu_use_pct"]
        assert report[f"hardware_{model}_peak_rss_mb"] > 100
        assert not any(key.startswith(f"hardware_{model}_gpu") for key in report)  # NVML only on CUDA


def test_the_resource_monitors_cpu_time_is_the_process_clocks_over_the_same_block():
    """Compared with a second measurement of the same block, not with thresholds a busy machine could break."""
    import time

    from duvio.benchmark.resources import ResourceMonitor

    def spin(cpu_s: float) -> float:  # burns cpu_s of this process's CPU time, however long that takes
        start = time.process_time()
        while time.process_time() - start < cpu_s:
            pass
        return time.process_time() - start

    with ResourceMonitor(torch.device("cpu")) as idle:
        start = time.process_time()
        time.sleep(0.2)
        idle_cpu = time.process_time() - start
    with ResourceMonitor(torch.device("cpu")) as busy:
        busy_cpu = spin(0.3)
    assert busy.summary["cpu_time_s"] == pytest.approx(busy_cpu, abs=0.03)  # the sampler thread's own share is small
    assert idle.summary["cpu_time_s"] == pytest.approx(idle_cpu, abs=0.03)
    assert idle.summary["wall_s"] >= 0.2 and busy.summary["wall_s"] >= busy.summary["cpu_time_s"] - 0.03
    assert busy.summary["cpu_use_pct"] > idle.summary["cpu_use_pct"]


@pytest.mark.gpu
def test_the_resource_monitor_reads_the_gpu_through_nvml():
    from duvio.benchmark.resources import ResourceMonitor

    if not torch.cuda.is_available():
        pytest.skip("no CUDA device")
    device = torch.device("cuda")
    with ResourceMonitor(device) as monitor:
        a = torch.randn(4096, 4096, device=device)
        for _ in range(50):
            a = a @ a / 64
    summary = monitor.summary
    assert summary["gpu_samples"] >= 1 and summary["gpu_power_w"] > 0 and summary["gpu_memory_mb"] > 64
    assert 0 <= summary["gpu_util_pct"] <= 100 and 0 < summary["gpu_temperature_c"] < 120


def test_bench_prints_a_table_by_default_and_skips_an_emulated_bf16_ceiling(capsys, monkeypatch):
    from duvio.cli import bench

    monkeypatch.setattr(bench, "auto_precision", lambda accelerator: "32-true")  # an AVX2-only CPU
    assert bench.main(["--parts", "stream", "--size", "64", "32", "--warmup", "0", "--stream-frames", "3", "--backbones", "mobilenet_v2",
                       "--matmul-size", "64"]) == 0
    captured = capsys.readouterr()
    out = captured.out
    assert captured.err.splitlines() == ["duvio-bench: measuring the matrix-multiply ceilings ...",
                                         "duvio-bench: measuring streaming latency ..."]  # each part as it goes
    assert out.startswith("| measure | value |") and "| stream_backbone | mobilenet_v2 |" in out
    assert "| matmul_tflops_bf16 | skipped: bf16 is emulated on this device |" in out


def test_the_timers_measure_the_median_of_what_they_time_after_the_warmup(monkeypatch):
    """On a fake clock that only the timed work advances: median_seconds and timed_fit (a training batch
    per cost) give the median of the timed costs; the warm-up's cost is not among them."""
    from types import SimpleNamespace

    import lightning as L

    from duvio.benchmark import timing
    from duvio.benchmark.training import timed_fit

    now = [0.0]
    monkeypatch.setattr(timing, "time", SimpleNamespace(perf_counter=lambda: now[0]))
    costs = iter([100.0, 3.0, 1.0, 2.0])

    def work() -> None:
        now[0] += next(costs)

    assert timing.median_seconds(work, warmup=1, repeats=3) == 2.0
    with pytest.raises(ValueError, match="repeats must be at least 1"):
        timing.median_seconds(work, warmup=0, repeats=0)

    class Costly(L.LightningModule):
        def __init__(self) -> None:
            super().__init__()
            self.weight = torch.nn.Parameter(torch.zeros(1))

        def training_step(self, batch, batch_idx):
            now[0] += float(batch["cost"])
            return (self.weight * 0).sum()

        def configure_optimizers(self):
            return torch.optim.SGD(self.parameters(), lr=0.1)

    batches = [{"cost": torch.tensor(c)} for c in (50.0, 4.0, 9.0, 5.0, 6.0)]
    assert timed_fit(Costly(), batches, "32-true", "cpu", warmup=1) == 5.5
