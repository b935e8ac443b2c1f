"""Sweeps through Hydra's launcher plugins: submitit (SLURM, and its local stand-in) and joblib."""

import torch
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from duvio.config import CONF_DIR
from tests.conftest import run_cli, tiny_overrides


def test_a_seed_sweep_runs_through_the_submitit_local_launcher(tiny_dataset, tmp_path):
    root, _ = tiny_dataset
    sweep = tmp_path / "sweep"
    run_cli("duvio-train", "-m", "hydra/launcher=submitit_local", "hydra.launcher.timeout_min=10", "experiment=quickstart",
            "trainer.max_epochs=1", *tiny_overrides(root, tmp_path / "cache"), "seed=0,1", f"hydra.sweep.dir={sweep}", cwd=tmp_path)
    assert (sweep / ".submitit").is_dir()  # the jobs went through submitit, not Hydra's basic launcher
    weights = []
    for number, seed in enumerate((0, 1)):
        run = sweep / str(number)
        assert OmegaConf.load(run / "config.yaml").seed == seed
        weights.append(torch.load(run / "checkpoints" / "last.ckpt", map_location="cpu", weights_only=True)["state_dict"])
    assert weights[0].keys() == weights[1].keys()
    assert any(not torch.equal(weights[0][k], weights[1][k]) for k in weights[0] if k.startswith("net."))


def _hydra_launcher(overrides: list[str]):
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        return compose(config_name="train", overrides=overrides, return_hydra_config=True).hydra.launcher


def test_the_slurm_preset_sets_the_documented_keys():
    launcher = _hydra_launcher(["hydra/launcher=slurm", "hydra.launcher.partition=gpu", "hydra.launcher.gpus_per_node=4",
                                "hydra.launcher.tasks_per_node=4", "hydra.launcher.timeout_min=60", "hydra.launcher.mem_gb=64"])
    assert launcher._target_ == "hydra_plugins.hydra_submitit_launcher.submitit_launcher.SlurmLauncher"
    assert (launcher.partition, launcher.gpus_per_node, launcher.tasks_per_node, launcher.timeout_min, launcher.mem_gb) == ("gpu", 4, 4, 60, 64)
    assert _hydra_launcher(["hydra/launcher=slurm"]).cpus_per_task == 8


def test_parallel_sweeps_take_the_joblib_launcher():
    launcher = _hydra_launcher(["hydra/launcher=joblib", "hydra.launcher.n_jobs=2"])
    assert launcher._target_ == "hydra_plugins.hydra_joblib_launcher.joblib_launcher.JoblibLauncher" and launcher.n_jobs == 2
