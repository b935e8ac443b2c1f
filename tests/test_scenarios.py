"""The underwater scenarios: shapes, ranges, severity, temporal consistency and exact repeats."""

import dataclasses
import math
from pathlib import Path

import pytest
import torch
from kornia.filters import gaussian_blur2d
from omegaconf import OmegaConf

from duvio.config import CONF_DIR, WaterConfig
from duvio.formation import (
    NOMINAL_HALF_FIELD,
    auto_gain_sensor,
    drifting_density,
    forward_scatter,
    gaussian_blur,
    medium_maps,
    off_axis_angle,
    turbid_medium,
)
from duvio.scenarios import DEFAULT_SEVERITY, SCENARIOS, build_scenario, changes_frames, degrade_with_snow_share


def _window(batch: int = 2, frames: int = 4, seed: int = 0) -> torch.Tensor:
    """Textured windows: the same frame repeated T times in each window."""
    g = torch.Generator().manual_seed(seed)
    base = torch.rand(batch, 1, 1, 48, 96, generator=g)
    base = torch.nn.functional.avg_pool2d(base.flatten(0, 1), 3, 1, 1).view(batch, 1, 1, 48, 96)
    return base.expand(batch, frames, 1, 48, 96).contiguous()


@pytest.mark.parametrize("name", sorted(SCENARIOS))
@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_shape_range_dtype(name, dtype):
    x = _window().to(dtype)
    torch.manual_seed(0)
    y = build_scenario(name)(x)
    assert y.shape == x.shape and y.dtype == dtype and y.device == x.device
    assert float(y.min()) >= 0.0 and float(y.max()) <= 1.0


@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_severity_zero_gives_the_input_back(name):
    x = _window()
    assert torch.equal(build_scenario(name, severity=0.0)(x), x)


@pytest.mark.parametrize("name", ["distortion", "turbid", "distortion+turbid"])
def test_degrades_and_repeats_exactly_under_a_seed(name):
    x = _window()
    scenario = build_scenario(name)
    torch.manual_seed(5)
    first = scenario(x)
    torch.manual_seed(5)
    second = scenario(x)
    torch.manual_seed(6)
    third = scenario(x)
    assert torch.equal(first, second)
    assert not torch.equal(first, third)
    assert (first - x).abs().mean() > 0.01


def _water(**overrides) -> WaterConfig:
    return dataclasses.replace(WaterConfig(), **overrides)


QUIET = {"read_std": 0.0, "shot_std": 0.0, "max_gain": 1.0, "light": [1.0, 1.0], "snow_brightness": [0.0, 0.0]}
"""Water without the sensor's noise and gain, the low light and the marine snow: the medium alone."""


def test_the_warp_is_shared_within_a_window_and_new_per_window():
    x = _window(batch=2, frames=5)
    x[1] = x[0]  # two windows with the same content
    scenario = build_scenario("distortion")
    torch.manual_seed(0)
    warped = scenario.stages[0](x)  # the per-window stage: warp and motion blur
    for t in range(1, 5):
        torch.testing.assert_close(warped[:, t], warped[:, 0])
    assert (warped[0] - warped[1]).abs().mean() > 1e-3
    torch.manual_seed(0)
    full = scenario(x)
    assert (full[0, 0] - full[0, 1]).abs().mean() > 1e-4, "noise must change per frame"


def test_a_still_medium_is_shared_within_a_window_and_new_per_window():
    x = _window(batch=2, frames=5)
    x[1] = x[0]
    still = build_scenario("turbid", 0.8, _water(density_drift=0.0, **QUIET))
    torch.manual_seed(0)
    murky = still(x)
    for t in range(1, 5):
        torch.testing.assert_close(murky[:, t], murky[:, 0])
    assert (murky[0] - murky[1]).abs().mean() > 1e-3
    torch.manual_seed(0)
    drifting = build_scenario("turbid", 0.8, _water(density_drift=0.05, **QUIET))(x)
    assert (drifting[0, 4] - drifting[0, 0]).abs().mean() > 1e-3, "the density map must drift from frame to frame"
    torch.manual_seed(0)
    full = build_scenario("turbid", 0.8)(x)
    assert (full[0, 0] - full[0, 1]).abs().mean() > 1e-3, "noise and snow must change per frame"


def _texture_contrast(frames: torch.Tensor) -> float:
    flat = frames.flatten(0, 1)
    return float((flat - torch.nn.functional.avg_pool2d(flat, 9, 1, 4, count_include_pad=False)).std())


def test_turbidity_lowers_contrast_and_lifts_black():
    x = _window(batch=4)
    quiet = _water(**QUIET)
    torch.manual_seed(1)
    light = build_scenario("turbid", 0.3, quiet)(x)
    torch.manual_seed(1)
    heavy = build_scenario("turbid", 1.0, quiet)(x)
    assert _texture_contrast(heavy) < _texture_contrast(light) < _texture_contrast(x)
    torch.manual_seed(1)
    assert build_scenario("turbid", severity=0.5)(torch.zeros(1, 2, 1, 32, 64)).mean() > 0.05


def test_low_light_and_auto_gain_make_noise_grow_with_turbidity_at_the_clean_mean_brightness():
    x = _window(batch=4, frames=2)

    def noise_and_mean(severity: float) -> tuple[float, float]:
        torch.manual_seed(3)
        frames = build_scenario("turbid", severity, _water(snow_brightness=[0.0, 0.0]))(x)
        return float((frames[:, 1] - frames[:, 0]).std() / math.sqrt(2)), float(frames.mean())

    (mild, mild_mean), (heavy, heavy_mean) = noise_and_mean(0.3), noise_and_mean(1.0)
    assert heavy > 3 * mild, (mild, heavy)
    assert mild_mean == pytest.approx(float(x.mean()), abs=0.03) and heavy_mean == pytest.approx(float(x.mean()), abs=0.03)


def test_marine_snow_persists_and_drifts_with_one_current():
    """On grey frames with the medium, light and noise off, frame t + 1's snow is frame t's moved by the current."""
    grey = torch.full((1, 3, 1, 64, 128), 0.3)
    water = _water(beta=[0.0, 0.0], light=[1.0, 1.0], read_std=0.0, shot_std=0.0, max_gain=1.0,
                   snow_speed=[0.05, 0.05], snow_spread=0.0, snow_particles=60)
    scenario = build_scenario("turbid", 1.0, water)
    torch.manual_seed(4)
    params = scenario.stages[0].generate_parameters(1, 3, 64, 128)
    torch.manual_seed(4)
    snow = 1.0 - (1.0 - scenario(grey)[0, :, 0]) / 0.7
    step_px = params["snow_velocity"][0, 0] * torch.tensor([127.0, 63.0])  # the current, pixels per frame
    assert float(step_px.norm()) == pytest.approx(0.05 * 63, rel=0.05)

    def best_shift(a: torch.Tensor, b: torch.Tensor) -> tuple[int, int]:
        shifts = [(dx, dy) for dx in range(-6, 7) for dy in range(-6, 7)]
        return max(shifts, key=lambda d: float((torch.roll(a, (d[1], d[0]), dims=(0, 1)) * b).sum()))

    for t in (0, 1):
        dx, dy = best_shift(snow[t], snow[t + 1])
        assert abs(dx - float(step_px[0])) <= 1.0 and abs(dy - float(step_px[1])) <= 1.0, ((dx, dy), step_px)
    assert float(snow[0].max()) > 0.2, "the snow must be visible"


def test_no_marine_snow_particles_means_no_snow_at_all():
    """With the medium, light and noise off, ``snow_particles=0`` leaves the frames as they were (not one particle)."""
    grey = torch.full((2, 3, 1, 64, 128), 0.3)
    calm = {"beta": [0.0, 0.0], "light": [1.0, 1.0], "read_std": 0.0, "shot_std": 0.0, "max_gain": 1.0}
    torch.manual_seed(0)
    assert torch.equal(build_scenario("turbid", 1.0, _water(**calm, snow_particles=0))(grey), grey)
    torch.manual_seed(0)
    assert not torch.equal(build_scenario("turbid", 1.0, _water(**calm, snow_particles=1))(grey), grey)


def test_the_snow_share_is_what_the_same_windows_without_their_snow_lack():
    """The frames are the scenario's own under the seed; less the share, they are the water drawn without snow
    (noise off: the snow's draws come before the noise's, so with noise the two waters' noise differs)."""
    video = 0.2 + 0.6 * torch.rand(2, 2, 1, 96, 128)
    turbid = build_scenario("turbid", 1.0)
    torch.manual_seed(3)
    expected = turbid(video)
    torch.manual_seed(3)
    frames, share = degrade_with_snow_share(turbid, video)
    assert torch.equal(frames, expected)
    assert float(share.max()) > 0.2 and float((share > 0.05).float().mean()) < 0.1, "bright and sparse, as flakes are"
    quiet = {"read_std": 0.0, "shot_std": 0.0}
    torch.manual_seed(3)
    frames, share = degrade_with_snow_share(build_scenario("turbid", 1.0, _water(**quiet)), video)
    torch.manual_seed(3)
    snowless = build_scenario("turbid", 1.0, _water(**quiet, snow_particles=0))(video)
    torch.testing.assert_close(frames - share, snowless)
    torch.manual_seed(3)
    noisy_frames, with_noise = degrade_with_snow_share(turbid, video, noise=1.0)
    assert torch.equal(noisy_frames, expected), "counting the noise in the share leaves the frames as they are"
    torch.manual_seed(3)
    _, quiet_share = degrade_with_snow_share(build_scenario("turbid", 1.0, _water(**quiet)), video, noise=1.0)
    torch.testing.assert_close(quiet_share, share), "without sensor noise the share is the snow's alone"
    torch.testing.assert_close(noisy_frames - with_noise, snowless), "less the share: the window without snow and noise"
    assert float((with_noise - quiet_share).std()) > 0.01, "the share carries the noise"
    torch.manual_seed(3)
    _, half = degrade_with_snow_share(turbid, video, noise=0.5)
    torch.manual_seed(3)
    _, snow_alone = degrade_with_snow_share(turbid, video)
    lit = (frames - share > 0.05) & (frames - share < 0.95)  # the camera's clamp cuts no noise there
    torch.testing.assert_close(half[lit], (snow_alone[lit] + with_noise[lit]) / 2), "half the noise counted: half-way"
    with pytest.raises(ValueError, match=r"noise is the share of the sensor's noise counted, in \[0, 1\], not 1.5"):
        degrade_with_snow_share(turbid, video, noise=1.5)
    for name, water in (("turbid", _water(snow_particles=0)), ("distortion", None), ("original", None)):
        assert torch.equal(degrade_with_snow_share(build_scenario(name, 1.0, water), video)[1], torch.zeros_like(video))
    with pytest.raises(ValueError, match="composition"):
        degrade_with_snow_share(build_scenario("distortion+turbid", 1.0), video)


def test_forward_scatter_mixes_the_frame_with_its_wide_blur_by_the_closed_form_share():
    h, w = 12, 20
    image = torch.rand(1, 1, h, w, dtype=torch.float64, generator=torch.Generator().manual_seed(5))
    transmission = torch.linspace(0.05, 0.9, h * w, dtype=torch.float64).view(1, 1, h, w)
    g, sigma = torch.tensor([0.6], dtype=torch.float64), torch.tensor([2.5], dtype=torch.float64)
    scattered = forward_scatter(image, transmission, g, sigma)
    blurred = gaussian_blur(image, 2.5)
    # transmission = exp(-2 beta d), so the share 1 - exp(-g beta d) is 1 - transmission ** (g / 2)
    beta_d = -torch.log(transmission) / 2
    share = 1 - torch.exp(-0.6 * beta_d)
    torch.testing.assert_close(scattered, (1 - share) * image + share * blurred)
    torch.testing.assert_close(forward_scatter(image, transmission, 0 * g, sigma), image)  # g = 0: no scattering
    flat = torch.full_like(image, 0.4)
    torch.testing.assert_close(forward_scatter(flat, transmission, g, sigma), flat)  # it conserves a uniform scene


def test_the_sensor_restores_the_clean_mean_and_amplifies_its_noise_by_the_gain():
    g = torch.Generator().manual_seed(6)
    radiance = 0.2 + 0.3 * torch.rand(2, 1, 16, 24, dtype=torch.float64, generator=g)
    noise = torch.randn(2, 1, 16, 24, dtype=torch.float64, generator=g)
    light, target = torch.tensor([0.25, 0.5], dtype=torch.float64), torch.tensor([0.3, 0.3], dtype=torch.float64)
    quiet = auto_gain_sensor(radiance, light, target, 0.0, 0.0, 16.0, noise)
    torch.testing.assert_close(quiet.mean(dim=(1, 2, 3)), target)  # the auto-gain's aim
    out = auto_gain_sensor(radiance, light, target, 0.01, 0.02, 16.0, noise)
    signal = radiance * light.view(2, 1, 1, 1)
    gain = (target / signal.mean(dim=(1, 2, 3))).view(2, 1, 1, 1)
    torch.testing.assert_close(out, (gain * (signal + (0.01 + 0.02 * signal.sqrt()) * noise)).clamp(0, 1))
    assert float(gain[0]) > 1.9 * float(gain[1])  # half the light: about twice the gain, twice the noise
    capped = auto_gain_sensor(radiance, light, target, 0.0, 0.0, 1.5, noise)
    torch.testing.assert_close(capped, (1.5 * signal).clamp(0, 1))  # the gain stops at max_gain
    bright = auto_gain_sensor(radiance, torch.ones(2, dtype=torch.float64), 0 * target, 0.0, 0.0, 16.0, noise)
    torch.testing.assert_close(bright, radiance)  # and never falls below 1


def test_the_density_map_drifts_by_its_offset_and_is_the_bilinear_upsampling_at_rest():
    coarse = torch.rand(2, 1, 5, 9, dtype=torch.float64, generator=torch.Generator().manual_seed(7))
    still = drifting_density(coarse, torch.zeros(2, 3, 2, dtype=torch.float64), 33, 65)
    expected = torch.nn.functional.interpolate(coarse, size=(33, 65), mode="bilinear", align_corners=True)
    for t in range(3):
        torch.testing.assert_close(still[t :: 3], expected)  # frames of a window follow one another
    offset = torch.zeros(2, 2, 2, dtype=torch.float64)
    offset[:, 1, 0] = 8 / 64  # 8 pixels to the right, in frame 1
    moved = drifting_density(coarse, offset, 33, 65)
    torch.testing.assert_close(moved[1, 0, :, :-8], expected[0, 0, :, 8:])


def test_turbid_water_ranges_come_from_the_config_and_bad_ranges_name_their_key():
    x = _window(batch=2)
    torch.manual_seed(8)
    clear = build_scenario("turbid", 1.0, _water(beta=[0.0, 0.0], **QUIET))(x)
    torch.testing.assert_close(clear, x)  # no attenuation, no light loss, no snow: the frames back
    with pytest.raises(ValueError, match="water.light"):
        build_scenario("turbid", 0.5, _water(light=[0.0, 0.5]))
    with pytest.raises(ValueError, match="water.beta"):
        build_scenario("turbid", 0.5, _water(beta=[0.6, 0.3]))
    with pytest.raises(ValueError, match="water.max_gain"):
        build_scenario("turbid", 0.5, _water(max_gain=0.5))


def test_the_yaml_water_lists_every_range_of_the_schema_with_its_default():
    """``conf/scenario/water/harbour.yaml`` is where the ranges are read and changed: it must spell out the schema."""
    listed = OmegaConf.load(Path(CONF_DIR) / "scenario" / "water" / "harbour.yaml")
    listed.pop("defaults")
    assert OmegaConf.to_container(listed) == dataclasses.asdict(WaterConfig())


def test_the_angle_off_the_axis_reaches_the_half_diagonal_at_the_corners():
    angle = off_axis_angle(3, 5)
    assert angle.shape == (3, 5) and float(angle[1, 2]) == 0.0
    corners = angle[[0, 0, -1, -1], [0, -1, 0, -1]]
    torch.testing.assert_close(corners, torch.full((4,), math.hypot(*NOMINAL_HALF_FIELD)))
    assert float(angle[1, 0]) == pytest.approx(NOMINAL_HALF_FIELD[0]) and float(angle[0, 2]) == pytest.approx(NOMINAL_HALF_FIELD[1])


def test_the_light_cone_defaults_to_cosine_and_the_result_stays_in_range():
    ones, density = torch.ones(1), torch.ones(1, 1, 6, 10)
    _, veil_k1 = medium_maps(ones, 0.3 * ones, 0.5 * ones, 0.7 * ones, density)
    _, veil_k0 = medium_maps(ones, 0.3 * ones, 0.5 * ones, 0.7 * ones, density, beam_exponent=0.0)
    cos_theta = torch.cos(torch.tensor(math.hypot(*NOMINAL_HALF_FIELD)))
    assert float(veil_k1[0, 0, 0, 0] / veil_k0[0, 0, 0, 0]) == pytest.approx(float(cos_theta), rel=1e-5)  # a corner
    white = turbid_medium(torch.ones(1, 1, 6, 10), torch.full((1, 1, 6, 10), 0.9), torch.full((1, 1, 6, 10), 0.5), 0 * ones, ones)
    assert float(white.max()) == 1.0


def test_gaussian_blur_filters_each_image_and_channel_with_its_own_sigma():
    image = torch.rand(2, 3, 20, 30, generator=torch.Generator().manual_seed(1))
    blurred = gaussian_blur(image, torch.tensor([0.8, 1.6]))
    for i, sigma in enumerate((0.8, 1.6)):
        size = 2 * math.ceil(3 * 1.6) + 1  # one kernel radius for the batch: the largest sigma's
        expected = gaussian_blur2d(image[i : i + 1], (size, size), (sigma, sigma), border_type="reflect")
        torch.testing.assert_close(blurred[i : i + 1], expected, atol=1e-5, rtol=1e-4)


def test_gaussian_blur_matches_kornia():
    image = torch.rand(3, 1, 20, 30)
    expected = gaussian_blur2d(image, (9, 9), (1.3, 1.3), border_type="reflect")
    torch.testing.assert_close(gaussian_blur(image, 1.3), expected, atol=1e-5, rtol=1e-4)


def test_gaussian_blur_keeps_a_half_precision_image_in_its_dtype():
    image = torch.rand(2, 1, 20, 30, generator=torch.Generator().manual_seed(3))
    for dtype in (torch.bfloat16, torch.float16):
        blurred = gaussian_blur(image.to(dtype), 1.3)
        assert blurred.dtype == dtype
        torch.testing.assert_close(blurred.float(), gaussian_blur(image, 1.3), atol=2e-2, rtol=0)


def test_a_sub_pixel_blur_of_a_two_pixel_image_is_nearly_the_image():
    """The smallest kernel has a radius of one pixel, which reflect padding allows down to 2 x 2 images."""
    image = torch.tensor([[[[0.2, 0.8], [0.5, 0.1]]]])
    torch.testing.assert_close(gaussian_blur(image, 0.2), image, atol=2e-5, rtol=0)  # neighbours weigh exp(-12.5)


def test_defaults_and_errors():
    assert build_scenario("turbid").severity == DEFAULT_SEVERITY["turbid"]
    assert changes_frames(build_scenario("turbid")) and changes_frames(build_scenario("original+distortion"))
    assert not changes_frames(build_scenario("original")) and not changes_frames(build_scenario("turbid+distortion", 0.0))
    with pytest.raises(ValueError, match="known: \\['distortion', 'original', 'turbid'\\]"):
        build_scenario("murky")
    with pytest.raises(ValueError, match="severity"):
        build_scenario("turbid", severity=1.5)
    with pytest.raises(ValueError, match="B, T, C, H, W"):
        build_scenario("turbid")(torch.rand(2, 1, 8, 8))


@pytest.mark.gpu
def test_the_formation_model_runs_on_the_gpu_like_on_the_cpu():
    g = torch.Generator().manual_seed(2)
    image, density = torch.rand(2, 1, 24, 40, generator=g), 0.5 + torch.rand(2, 1, 24, 40, generator=g)
    scalars = [torch.tensor(v) for v in ([1.5, 2.0], [0.3, 0.5], [0.4, 0.7], [0.6, 0.8])]
    g, sigma = torch.tensor([0.5, 0.8]), torch.tensor([0.7, 4.4])

    def turbid(device: str) -> torch.Tensor:
        maps = medium_maps(*(s.to(device) for s in scalars), density.to(device), beam_exponent=1.5)
        return turbid_medium(image.to(device), *maps, g.to(device), sigma.to(device))

    on_gpu = turbid("cuda")
    assert on_gpu.device.type == "cuda"
    torch.testing.assert_close(on_gpu.cpu(), turbid("cpu"), atol=1e-5, rtol=1e-4)
    for sigma in (1.3, 0.2):  # one float sigma for the batch, as the scenarios pass it
        torch.testing.assert_close(gaussian_blur(image.cuda(), sigma).cpu(), gaussian_blur(image, sigma), atol=1e-5, rtol=1e-4)
