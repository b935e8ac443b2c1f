"""IMU augmentation: its closed form, held samples, one bias per window, training only."""

import pytest
import torch
from omegaconf import OmegaConf

from duvio.config import ScenarioConfig
from duvio.data.datamodule import PoseDataModule
from duvio.data.imu_augment import IMU_ERRORS_AT_FULL_STRENGTH, RandomImuErrors, imu_errors
from tests.data.test_datamodule import _data


def test_the_errors_follow_their_closed_form_and_a_dropped_sample_repeats_the_one_before():
    g = torch.Generator().manual_seed(0)
    imu, noise = torch.randn(2, 3, 4, 6, generator=g), 0.1 * torch.randn(2, 3, 4, 6, generator=g)
    bias, scale = torch.randn(2, 6, generator=g), 0.05 * torch.randn(2, 6, generator=g)
    none = torch.zeros(2, 3, 4, dtype=torch.bool)
    expected = imu * (1 + scale[:, None, None]) + bias[:, None, None] + noise
    torch.testing.assert_close(imu_errors(imu, bias, scale, noise, none), expected)
    dropped = none.clone()
    dropped[0, 1, 2] = dropped[0, 1, 3] = dropped[0, 2, 0] = True  # three in a row, across a frame pair's border
    dropped[1, 0, 0] = True  # the very first sample: nothing to hold, kept
    held = imu_errors(imu, bias, scale, noise, dropped)
    for pair, sample in ((1, 2), (1, 3), (2, 0)):
        torch.testing.assert_close(held[0, pair, sample], expected[0, 1, 1])
    torch.testing.assert_close(held[1, 0, 0], expected[1, 0, 0])
    torch.testing.assert_close(held[0, 2, 1:], expected[0, 2, 1:])


def test_random_errors_are_one_bias_per_window_of_the_documented_size():
    torch.manual_seed(1)
    still = torch.zeros(4000, 2, 11, 6)  # a resting IMU: what comes out is the errors alone
    out = RandomImuErrors(1.0)(still)
    per_window = out.mean(dim=(1, 2))  # the bias (the noise averages out over 22 samples)
    sizes = IMU_ERRORS_AT_FULL_STRENGTH
    assert float(per_window[:, :3].std()) == pytest.approx(sizes["gyro_bias"], rel=0.1)
    assert float(per_window[:, 3:].std()) == pytest.approx(sizes["accel_bias"], rel=0.1)
    within = (out - per_window[:, None, None]).std(dim=(0, 1, 2))
    assert float(within[:3].mean()) == pytest.approx(sizes["gyro_noise"], rel=0.15)
    half = RandomImuErrors(0.5)(still)
    assert float(half.mean(dim=(1, 2))[:, 3:].std()) == pytest.approx(0.5 * sizes["accel_bias"], rel=0.1)
    assert torch.equal(RandomImuErrors(0.0)(still), still)
    with pytest.raises(ValueError, match=r"data.imu_augmentation must be in \[0, 1\], got 1.5"):
        RandomImuErrors(1.5)


def test_only_training_windows_get_imu_errors(tiny_dataset, tmp_path):
    data = _data(tiny_dataset[0], tmp_path, imu_augmentation=1.0)
    module = PoseDataModule(data, OmegaConf.structured(ScenarioConfig()), progress=False)
    module.prepare_data()
    module.setup()
    raw = next(iter(module.train_dataloader()))
    torch.manual_seed(0)
    augmented = module.prepare_batch(raw, "train")
    assert (augmented["imu"] - raw["imu"]).abs().mean() > 1e-3
    assert torch.equal(augmented["gyro_rotation"], raw["gyro_rotation"]), "the gyro prior keeps the recorded gyro"
    val = next(iter(module.val_dataloader()))
    assert torch.equal(module.prepare_batch(val, "val")["imu"], val["imu"])
