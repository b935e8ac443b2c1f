"""The underwater scenarios: shapes, ranges, severity, temporal consistency and exact repeats."""

import math

import pytest
import torch
from kornia.filters import gaussian_blur2d

from duvio.formation import (
    NOMINAL_HALF_FIELD,
    gaussian_blur,
    medium_maps,
    off_axis_angle,
    turbid_medium,
)
from duvio.scenarios import DEFAULT_SEVERITY, SCENARIOS, build_scenario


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


@pytest.mark.parametrize("name", ["distortion", "turbid"])
def test_medium_and_warp_are_shared_within_a_window_and_new_per_window(name):
    x = _window(batch=2, frames=5)
    x[1] = x[0]  # two windows with the same content
    scenario = build_scenario(name)
    torch.manual_seed(0)
    per_window = scenario.per_window(x)
    for t in range(1, 5):
        torch.testing.assert_close(per_window[:, t], per_window[:, 0])
    assert (per_window[0] - per_window[1]).abs().mean() > 1e-3
    torch.manual_seed(0)
    full = scenario(x)
    assert (full[0, 0] - full[0, 1]).abs().mean() > 1e-4, "noise (and snow) must change per frame"


def _texture_contrast(frames: torch.Tensor) -> float:
    flat = frames.flatten(0, 1)
    return float((flat - torch.nn.functional.avg_pool2d(flat, 9, 1, 4, count_include_pad=False)).std())


def test_turbidity_lowers_contrast_and_lifts_black():
    x = _window(batch=4)
    torch.manual_seed(1)
    light = build_scenario("turbid", severity=0.3).per_window(x)  # the medium alone, no snow or noise
    torch.manual_seed(1)
    heavy = build_scenario("turbid", severity=1.0).per_window(x)
    assert _texture_contrast(heavy) < _texture_contrast(light) < _texture_contrast(x)
    torch.manual_seed(1)
    assert build_scenario("turbid", severity=0.5)(torch.zeros(1, 2, 1, 32, 64)).mean() > 0.05


def test_turbid_medium_follows_the_formation_model():
    image = torch.full((1, 1, 8, 8), 0.5)
    ones, density = torch.ones(1), torch.ones(1, 1, 8, 8)
    clear = turbid_medium(image, *medium_maps(ones, 0 * ones, 0 * ones, 0.6 * ones, density), 0 * ones)
    torch.testing.assert_close(clear, image)
    transmission, backscatter = medium_maps(2 * ones, 0.5 * ones, 0.5 * ones, 0.6 * ones, density)
    murky = turbid_medium(image, transmission, backscatter, 0 * ones)
    centre_range = 2.0 / torch.cos(torch.tensor(0.05))  # near the optical axis
    expected = 0.5 * torch.exp(-2 * 0.5 * centre_range) + 0.6 * (1 - torch.exp(-0.5 * centre_range))
    assert float(murky[0, 0, 3:5, 3:5].mean()) == pytest.approx(float(expected), abs=0.03)


def test_every_pixel_follows_the_formation_model_with_unequal_coefficients():
    h, w, altitude, beta_d, beta_b, veil, k = 6, 10, 1.7, 0.3, 0.55, 0.7, 2.0
    density = torch.linspace(0.6, 1.4, h * w, dtype=torch.float64).view(1, 1, h, w)
    scalars = [torch.tensor([v], dtype=torch.float64) for v in (altitude, beta_d, beta_b, veil)]
    transmission, backscatter = medium_maps(*scalars, density, beam_exponent=k)
    # The closed form, pixel by pixel: angle off the axis from the half field of view at the borders.
    ys = [(-1.0 + 2.0 * i / (h - 1)) * NOMINAL_HALF_FIELD[1] for i in range(h)]
    xs = [(-1.0 + 2.0 * j / (w - 1)) * NOMINAL_HALF_FIELD[0] for j in range(w)]
    for i in range(h):
        for j in range(w):
            theta = math.hypot(xs[j], ys[i])
            depth = float(density[0, 0, i, j]) * altitude / math.cos(theta)
            assert float(transmission[0, 0, i, j]) == pytest.approx(math.exp(-2 * beta_d * depth), rel=1e-5)
            veil_ij = veil * (1 - math.exp(-beta_b * depth)) * math.cos(theta) ** k
            assert float(backscatter[0, 0, i, j]) == pytest.approx(veil_ij, rel=1e-5)
    image = torch.rand(1, 1, h, w, dtype=torch.float64, generator=torch.Generator().manual_seed(0))
    turbid = turbid_medium(image, transmission, backscatter, torch.tensor([0.0], dtype=torch.float64))
    torch.testing.assert_close(turbid, (image * transmission + backscatter).clamp(0, 1))
    blurred = turbid_medium(image, transmission, backscatter, torch.tensor([1.0], dtype=torch.float64))
    torch.testing.assert_close(blurred, (gaussian_blur(image, 1.0) * transmission + backscatter).clamp(0, 1))
    assert not torch.allclose(blurred, turbid)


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
    white = turbid_medium(torch.ones(1, 1, 6, 10), torch.full((1, 1, 6, 10), 0.9), torch.full((1, 1, 6, 10), 0.5), 0 * ones)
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
    sigma = torch.tensor([0.7, 1.4])

    def turbid(device: str) -> torch.Tensor:
        maps = medium_maps(*(s.to(device) for s in scalars), density.to(device), beam_exponent=1.5)
        return turbid_medium(image.to(device), *maps, sigma.to(device))

    on_gpu = turbid("cuda")
    assert on_gpu.device.type == "cuda"
    torch.testing.assert_close(on_gpu.cpu(), turbid("cpu"), atol=1e-5, rtol=1e-4)
    for sigma in (1.3, 0.2):  # one float sigma for the batch, as the scenarios pass it
        torch.testing.assert_close(gaussian_blur(image.cuda(), sigma).cpu(), gaussian_blur(image, sigma), atol=1e-5, rtol=1e-4)
