"""``duvio-synth``: write a synthetic harbor dataset in exactly the AQUALOC layout."""

from __future__ import annotations

import time

import hydra

from duvio.cli import hydra_command, user_errors
from duvio.config import CONF_DIR, SynthConfig, absolute
from duvio.data.aqualoc import HARBOR
from duvio.data.summary import format_table, summarize
from duvio.synth.generator import generate_dataset, site_folder


def folder_size_mb(path) -> float:
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file()) / 2**20


@hydra_command("duvio-synth")
@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="synth")
def main(cfg: SynthConfig) -> None:
    out_dir = absolute(cfg.out_dir)
    started = time.perf_counter()
    with user_errors("duvio-synth"):
        generated = generate_dataset(
            out_dir,
            list(cfg.sequences),
            seed=cfg.seed,
            num_frames=cfg.num_frames,
            trajectory_file=absolute(cfg.trajectory) if cfg.trajectory else None,
            imu_noise=cfg.imu_noise,
            gt_gaps=cfg.gt_gaps,
            seabed_texels=cfg.seabed_texels,
            workers=cfg.workers,
            progress=cfg.progress,
            reuse=cfg.reuse,
            seabed_look=cfg.seabed_look,
        )
    root = site_folder(out_dir)
    written = {g.number for g in generated}
    reused = [HARBOR.sequence_name(n) for n in cfg.sequences if n not in written]
    print(format_table(summarize(root)))
    if reused:
        print(f"reused {', '.join(reused)} (already written with these settings; reuse=false rewrites them)")
    print(f"dataset {root} ({folder_size_mb(root):.0f} MiB) ready in {time.perf_counter() - started:.1f} s")


if __name__ == "__main__":
    main()
