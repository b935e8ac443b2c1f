"""Study: the release behind an oracle that knows the water, the ceiling of any inverting dehazer.

``turbid_oracle`` degrades each window exactly as ``turbid`` does (the same draws, so the same frames
for a given seed) and then undoes the camera's auto-gain and the medium with the drawn values:
``J = (out / (gain * light) - backscatter) / transmission``. What no inversion removes stays: the
sensor's noise (amplified by ``1 / transmission``), the marine snow, the forward scatter's blur and
the clipping. ``turbid_oracle_floor`` is the same with the transmission floored at 0.1, the usual
guard of dark-channel dehazing against amplifying noise where the water took nearly everything.
``turbid_oracle_noiseless`` and ``turbid_oracle_snowless`` render the same windows without the
sensor's noise, or without the marine snow, before inverting them: what a perfect denoiser, or a
perfect snow remover, in front of the inversion would leave; ``turbid_oracle_scatter_only`` takes out
both, so only the forward scatter's blur and the clipping stay.

One ``duvio-eval`` run per severity with every rung beside raw ``turbid``, so the ratios pair the
same windows; then the table.

Usage: python experiments/dehazing_effect/oracle_inversion.py OUT_DIR [duvio-eval OVERRIDE ...]
    (defaults: the release, h01/h07/h08/h09, severities 0.75 and 1.0) -> OUT_DIR/oracle_inversion.md
"""

import statistics
import sys
from collections.abc import Sequence
from pathlib import Path

from omegaconf import OmegaConf
from torch import Tensor

import duvio.scenarios
from duvio.config import WaterConfig
from duvio.data.transforms import resize_frames
from duvio.evaluation.sweep import read_sweep
from duvio.scenarios import RandomTurbidWater, Scenario

SEQUENCES = ("h01", "h07", "h08", "h09")
ORACLES = {
    "turbid_oracle": (0.0, True, True),
    "turbid_oracle_floor": (0.1, True, True),
    "turbid_oracle_noiseless": (0.0, False, True),
    "turbid_oracle_snowless": (0.0, True, False),
    "turbid_oracle_scatter_only": (0.0, False, False),
}
"""Each oracle's (transmission floor, whether the sensor's noise is drawn, whether the marine snow is)."""
RELEASE = Path(__file__).resolve().parents[1] / "motion_from_images" / "uvio_motion.ckpt"


class OracleInversion(RandomTurbidWater):
    """``turbid`` water followed by its exact inversion from the drawn medium, gain and light.

    Args:
        severity: 0 (clear water) to 1 (extreme turbidity).
        water: the ranges the parameters are drawn from.
        floor: the smallest transmission divided by (0: none).
        noise: whether the sensor's noise is drawn (its draws are taken either way, so the windows match).
        snow: whether the marine snow is drawn (likewise).
    """

    def __init__(self, severity: float, water: WaterConfig, floor: float, noise: bool = True, snow: bool = True) -> None:
        super().__init__(severity, water if noise else OmegaConf.merge(water, {"read_std": 0.0, "shot_std": 0.0}))
        self.floor = floor
        self.snow = snow

    def forward(self, video: Tensor) -> Tensor:
        """(B, T, C, H, W) clean -> the same, degraded then inverted."""
        p = self.draw(video)
        radiance = self.radiance(video, p if self.snow else {**p, "snow_start": p["snow_start"][:, :0]})
        return self.invert(video, self.sense(video, radiance, p), radiance, p)

    def invert(self, video: Tensor, frames: Tensor, radiance: Tensor, p: dict[str, Tensor]) -> Tensor:
        """Undoes the auto-gain (as the camera set it for ``radiance``), the light and the medium of draws ``p``,
        at the size of ``frames`` (the medium's maps resized to it).

        Shape:
            (B, T, C, H, W) clean ``video``, (B, T, C, h, w) sensed ``frames``, (B * T, C, H, W) ``radiance``
            -> (B, T, C, h, w).
        """
        transmission, backscatter = (resize_frames(m, (frames.shape[-1], frames.shape[-2])) for m in self.medium(video, p))
        light = p["light"].repeat_interleave(video.shape[1], dim=0).view(-1, 1, 1, 1)
        clean_mean = video.flatten(0, 1).mean(dim=(1, 2, 3), keepdim=True)
        gain = (clean_mean / (light * radiance).mean(dim=(1, 2, 3), keepdim=True).clamp(min=1e-6)).clamp(1.0, self.water.max_gain)
        inverted = (frames.flatten(0, 1) / (gain * light) - backscatter) / transmission.clamp(min=max(self.floor, 1e-6))
        return inverted.clamp(0.0, 1.0).view(frames.shape)


def register() -> None:
    """Makes the names of :data:`ORACLES` scenarios that ``duvio-eval`` accepts."""
    for name, terms in ORACLES.items():
        duvio.scenarios.SCENARIOS[name] = lambda s, w, n=name, t=terms: Scenario(n, s, [OracleInversion(s, w, *t)], draws_as="turbid")


def table(out: Path, names: Sequence[str] = tuple(ORACLES)) -> str:
    """Per severity and sequence: U-VIO's translation RMSE (mean of thirds) and each scenario of ``names`` over it."""
    lines = ["| severity | sequence | U-VIO (m) | " + " | ".join(f"{n} (m) | / U-VIO" for n in names) + " |",
             "|---|---|---|" + "---|---|" * len(names)]
    for run in sorted(read_sweep(out)[0], key=lambda r: float(r.overrides["severity"])):
        if run.metrics is None:
            continue
        for sequence in SEQUENCES:
            if sequence not in run.metrics:
                continue
            error = {n: statistics.mean(m["model"]["trans_rmse_m"]) for n, m in run.metrics[sequence].items()}
            cells = " | ".join(f"{error[n]:.4f} | {error[n] / error['turbid']:.3f}" for n in names)
            lines.append(f"| {float(run.overrides['severity']):g} | {sequence} | {error['turbid']:.4f} | {cells} |")
    return "\n".join(lines) + "\n"


def beside_turbid(out: Path, names: Sequence[str], overrides: list[str], table_name: str) -> None:
    """``duvio-eval`` of the release, one job per severity with the scenarios ``names`` beside ``turbid``; then the table."""
    from duvio.cli.eval import main

    sys.argv = ["duvio-eval", "-m", f"ckpt_path={RELEASE}", "severity=0.75,1.0", f"scenarios=[turbid,{','.join(names)}]",
                "data.test_sequences=[1,7,8,9]", "progress=false", *overrides, f"hydra.sweep.dir={out}"]
    main()
    (out / table_name).write_text(text := table(out, names))
    print(text)


if __name__ == "__main__":
    register()
    beside_turbid(Path(sys.argv[1]), list(ORACLES), sys.argv[2:], "oracle_inversion.md")
