"""Study: how much of the marine snow an ``affine_snow`` dehazer's flake layer finds, on frames it never saw.

Every ``--every``-th frame of the test sequences, with the frame after it, degraded by ``turbid`` as one
window at the degradation size (seeded per frame, as ``duvio-eval-dehazer`` seeds them) and resized to
the dehazer's size; per severity, the share of the snow's energy that the flake layer explains,
``1 - |f - s|^2 / |s|^2`` over all frames (1: every flake found and nothing else; 0: as good as finding
none; below 0: flakes where there are none), and the snow's own root mean square. With ``--noise`` the share
counts the sensor's noise too (the frame less the same window without its snow and without noise): how much of
the snow and the noise together the layer takes out.

Usage: python experiments/dehazing_effect/flake_layer.py DEHAZER.pt OUT.json [--every N] [--severities 0.5,0.75,1.0] [--noise]
    (the embedded synthetic dataset, at the dehazer's frame sizes)
"""

import argparse
import json
from pathlib import Path

import torch
from omegaconf import OmegaConf

from duvio.config import compose_command
from duvio.data.datamodule import DehazeDataModule
from duvio.data.transforms import degradation_seed, resize_frames, to_network_input
from duvio.errors import atomic_path
from duvio.models.dehazer import load_dehazer
from duvio.scenarios import build_scenario, degrade_with_snow_share

SEQUENCES = [1, 7, 8, 9]


def test_frames(data: dict, every: int) -> DehazeDataModule:
    """The test frames, each with the one after it, of ``duvio-train-dehazer``'s data (the embedded synthetic
    dataset) with the ``data`` overrides."""
    config = OmegaConf.merge(compose_command("train_dehazer").data, {"num_workers": 0}, data)
    module = DehazeDataModule(config, ["turbid"], test_every=every, progress=False, stages=("test",), next_frame=True)
    module.prepare_data()
    module.setup("test")
    return module


def explained(dehazer: torch.nn.Module, module: DehazeDataModule, severity: float, noise: bool = False) -> dict:
    """The flake layer's explained share of the snow's energy (with ``noise``, of the snow's and the noise's) over the
    test split at ``severity``, and that share's RMS."""
    scenario = build_scenario("turbid", severity)
    error = energy = pixels = 0.0
    names = module.datasets["test"].names
    for raw in module.test_dataloader():
        window = torch.stack([raw["frame"], raw["next_frame"]], 1)  # (B, 2, 1, H, W) uint8
        sensor = to_network_input(window, module.working_size(window, True))
        for b in range(len(window)):
            seed = degradation_seed(module.seed, "turbid", names[int(raw["sequence"][b])], int(raw["row"][b]))
            with torch.random.fork_rng():
                torch.manual_seed(seed)
                frames, share = degrade_with_snow_share(scenario, sensor[b : b + 1], float(noise))
            frames, share = resize_frames(frames, module.image_size), resize_frames(share, module.image_size)[0]
            with torch.no_grad():
                flakes = dehazer.flakes(dehazer.maps(frames[0]))
            error += float((flakes - share).square().sum())
            energy += float(share.square().sum())
            pixels += share.numel()
    return {"explained": 1.0 - error / energy, "snow_rms": (energy / pixels) ** 0.5}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dehazer", type=Path)
    parser.add_argument("out", type=Path)
    parser.add_argument("--every", type=int, default=25)
    parser.add_argument("--severities", default="0.5,0.75,1.0")
    parser.add_argument("--noise", action="store_true", help="the share counts the sensor's noise too")
    args = parser.parse_args()
    spec, dehazer = load_dehazer(args.dehazer)
    module = test_frames({**spec.get("frames", {}), "test_sequences": SEQUENCES}, args.every)
    results = {f"{float(s):g}": explained(dehazer, module, float(s), args.noise) for s in args.severities.split(",")}
    with atomic_path(args.out) as tmp:
        tmp.write_text(json.dumps({"dehazer": str(args.dehazer), "sequences": SEQUENCES, "every": args.every, "noise": args.noise, **results}, indent=1))
    print(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
