"""Study: which part of an ``affine_snow`` dehazer helps the release, and which harms it.

The oracle ladder (``oracle_inversion.py``) says the marine snow is what keeps an inversion from
helping; the ``affine_snow`` dehazer's flake layer finds most of the snow's energy, yet behind the
release it reads a bias ahead. Each scenario here renders ``turbid``'s own draws (the same windows as
raw ``turbid`` in the same run) and then puts one part of the learned head, or its perfect
counterpart, in front of the release:

- ``turbid_dehazed``: the whole head, ``exp(g) * (x - n - f) + b`` (what DU-VIO sees);
- ``turbid_without_flakes``: the head with its flake layer taken out, ``exp(g) * (x - n) + b``;
- ``turbid_flakes_out``: only the flake layer, ``x - f``;
- ``turbid_snow_out``: the drawn snow's own share taken out, ``x - s`` (a perfect snow remover: the
  frame the camera would have taken without the snow);
- ``turbid_snow_noise_out``: the frame the camera would have taken without the snow and without its
  sensor noise (a perfect snow remover and denoiser that leaves the medium as it is);
- ``turbid_snow_out_denoised_2`` and ``_4``: without the snow and with its noise cut by sqrt(2) or 2, as
  averaging 2 or 4 perfectly aligned frames of fresh noise would (a perfect snow remover behind a
  perfect multi-frame denoiser);
- ``turbid_flakes_out_inverted`` and ``turbid_snow_out_inverted``: the same, then the exact inversion
  of the drawn medium, light and auto-gain (:class:`oracle_inversion.OracleInversion`; the gain the
  camera sets for the water without the snow).

Each part acts where ``--at`` says: ``network`` (the default), on the frames resized to the pose
network's size, as ``duvio-eval dehazer_checkpoint=...`` runs a dehazer; ``degradation``, on the frames
at the size the water was rendered at (twice the network's here), before the resize, the dehazer's
maps computed at its own size and applied there (:class:`~duvio.models.dehazer.DehazeGenerator`'s
``work_size``). One ``duvio-eval`` run per severity with every part beside raw ``turbid``; then the table.

Usage: python experiments/dehazing_effect/head_parts.py DEHAZER.pt OUT_DIR [--at network|degradation] [--parts NAME,...]
    [duvio-eval OVERRIDE ...]
    (defaults: the release, h01/h07/h08/h09, severities 0.75 and 1.0) -> OUT_DIR/head_parts.md; DEHAZER.pt may be
    ``none`` when every part is a drawn one (the snow's own share, with or without noise), which needs no dehazer;
    ``--at network`` then acts at the release's size.
"""

import argparse
from pathlib import Path

import torch
from oracle_inversion import RELEASE, OracleInversion, beside_turbid
from torch import Tensor, nn

import duvio.scenarios
from duvio.config import WaterConfig
from duvio.data.transforms import resize_frames
from duvio.models.dehazer import load_dehazer
from duvio.scenarios import Scenario
from duvio.tasks.pose import PoseTask

PARTS = {
    "turbid_dehazed": ("head", False),
    "turbid_without_flakes": ("head_without_flakes", False),
    "turbid_flakes_out": ("flakes", False),
    "turbid_snow_out": ("snow", False),
    "turbid_snow_noise_out": ("snow_noise", False),
    "turbid_snow_out_denoised_2": ("snow_denoised_2", False),
    "turbid_snow_out_denoised_4": ("snow_denoised_4", False),
    "turbid_flakes_out_inverted": ("flakes", True),
    "turbid_snow_out_inverted": ("snow", True),
}
"""Each scenario's (what is taken out of the turbid frames, whether the medium is inverted after)."""
NOISE_TAKEN = {"snow": 0.0, "snow_noise": 1.0, "snow_denoised_2": 1 - 2**-0.5, "snow_denoised_4": 0.5}
"""Of the drawn removals, the share of the sensor's noise each takes out with the snow (averaging N aligned frames: 1 - 1 / sqrt(N))."""
REMOVALS = ("head", "head_without_flakes", "flakes", *NOISE_TAKEN)


class HeadPart(OracleInversion):
    """``turbid`` water, then one part of an ``affine_snow`` dehazer (or the drawn snow) taken out of it.

    Args:
        severity: 0 (clear water) to 1 (extreme turbidity).
        water: the ranges the parameters are drawn from.
        dehazer: an ``affine_snow`` :class:`~duvio.models.dehazer.DehazeGenerator` reading one frame at a time
            (``None`` for the drawn removals, :data:`NOISE_TAKEN`).
        removal: one of :data:`REMOVALS`.
        inverted: whether the exact inversion of the drawn medium follows.
        size: (W, H) to resize the turbid frames to before the part acts (``None``: it acts at their own size).
    """

    def __init__(self, severity: float, water: WaterConfig, dehazer: nn.Module | None, removal: str, inverted: bool,
                 size: tuple[int, int] | None = None) -> None:
        super().__init__(severity, water, floor=0.0)
        if removal not in REMOVALS:
            raise ValueError(f"unknown removal {removal!r}; known: {REMOVALS}")
        if removal not in NOISE_TAKEN and (getattr(dehazer, "output", None) != "affine_snow" or dehazer.previous_frame):
            raise ValueError("the head's parts are an affine_snow dehazer's that reads one frame at a time")
        self.dehazer, self.removal, self.inverted, self.size = dehazer, removal, inverted, size

    def forward(self, video: Tensor) -> Tensor:
        """(B, T, C, H, W) clean -> degraded, then the part taken out: (B, T, C, H, W), or at ``size``."""
        p = self.draw(video)
        frames, share = self.with_snow_share(video, p, noise=NOISE_TAKEN.get(self.removal, 0.0))
        size = self.size or (video.shape[-1], video.shape[-2])
        frames, share = resize_frames(frames, size), resize_frames(share, size)
        restored = frames - share if self.removal in NOISE_TAKEN else self.take_out(frames)
        if not self.inverted:
            return restored.clamp(0.0, 1.0)
        return self.invert(video, restored, self._through_medium(video, p), p)

    @torch.no_grad()
    def take_out(self, frames: Tensor) -> Tensor:
        """Applies the dehazer's part to (B, T, C, H, W) frames -> the same shape."""
        flat = frames.flatten(0, 1)
        maps = self.dehazer.to(flat.device).maps(flat)
        if self.removal == "flakes":
            return (flat - self.dehazer.flakes(maps)).view(frames.shape)
        if self.removal == "head_without_flakes":
            log_gain, offset, noise, _ = maps.chunk(4, dim=1)
            maps = torch.cat([log_gain, offset, noise, torch.zeros_like(noise)], dim=1)
        return self.dehazer.restore(flat, maps).view(frames.shape)


def register(dehazer_file: str | Path | None, at: str = "network", parts: list[str] | tuple[str, ...] = tuple(PARTS)) -> None:
    """Makes the names of ``parts`` (of :data:`PARTS`) scenarios that ``duvio-eval`` accepts, with the dehazer of
    ``dehazer_file`` acting ``at`` the network's size (the size its file records; without a file, the release's)
    or the degradation size; ``dehazer_file`` may be ``None`` when every part is a drawn removal."""
    if at not in ("network", "degradation"):
        raise ValueError(f"--at is network or degradation, not {at!r}")
    if dehazer_file is None:
        if needing := [name for name in parts if PARTS[name][0] not in NOISE_TAKEN]:
            raise ValueError(f"the parts {needing} are a dehazer's: give its file")
        spec, dehazer = {"frames": PoseTask.from_checkpoint(RELEASE)[0].frames}, None
    else:
        spec, dehazer = load_dehazer(dehazer_file)
    size = tuple(spec["frames"]["image_size"]) if at == "network" else None
    for name in parts:
        removal, inverted = PARTS[name]
        duvio.scenarios.SCENARIOS[name] = lambda s, w, n=name, r=removal, i=inverted: Scenario(
            n, s, [HeadPart(s, w, dehazer, r, i, size)], draws_as="turbid")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dehazer")
    parser.add_argument("out", type=Path)
    parser.add_argument("--at", default="network", choices=("network", "degradation"))
    parser.add_argument("--parts", default=",".join(PARTS), help="the parts to run, comma-separated (default: all)")
    args, overrides = parser.parse_known_args()
    if unknown := set(parts := args.parts.split(",")) - set(PARTS):
        parser.error(f"unknown parts {sorted(unknown)}; known: {list(PARTS)}")
    register(None if args.dehazer == "none" else args.dehazer, args.at, parts)
    beside_turbid(args.out, parts, overrides, "head_parts.md")
