"""Sweeps through Hydra's launcher plugins: submitit (SLURM, and its local stand-in) and joblib."""

import os

import pytest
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


def _compose(config: str, overrides: list[str]):
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        return compose(config_name=config, overrides=overrides, return_hydra_config=True)


def test_the_slurm_preset_writes_the_sbatch_header_it_promises(tmp_path, monkeypatch):
    """The preset's keys go to submitit as hydra-submitit-launcher passes them (shared keys plain, the rest
    prefixed ``slurm_``), so a misspelt key fails here, and sbatch would get one task per node with 8 CPUs."""
    import submitit
    from hydra_plugins.hydra_submitit_launcher.config import BaseQueueConf

    launcher = OmegaConf.to_container(_compose("train", ["hydra/launcher=slurm", "hydra.launcher.partition=gpu"]).hydra.launcher)
    assert launcher.pop("_target_").endswith("submitit_launcher.SlurmLauncher")
    srun = tmp_path / "bin" / "srun"  # submitit looks for it before it writes anything
    srun.parent.mkdir()
    srun.write_text("#!/bin/sh\n")
    srun.chmod(0o755)
    monkeypatch.setenv("PATH", f"{srun.parent}:{os.environ['PATH']}")
    executor = submitit.AutoExecutor(folder=tmp_path / "jobs", cluster="slurm")
    shared, init = set(OmegaConf.structured(BaseQueueConf).keys()), {"submitit_folder", "max_num_timeout"}
    executor.update_parameters(**{k if k in shared else f"slurm_{k}": v for k, v in launcher.items() if k not in init})
    header = {line for line in executor._executor._make_submission_file_text("duvio-train", "0").splitlines() if line.startswith("#SBATCH")}
    assert {"#SBATCH --partition=gpu", "#SBATCH --nodes=1", "#SBATCH --ntasks-per-node=1", "#SBATCH --cpus-per-task=8",
            "#SBATCH --gpus-per-node=1", "#SBATCH --mem=32GB", "#SBATCH --time=720"} <= header


@pytest.mark.parametrize(("config", "preset"), [("train", "optuna"), ("train_dehazer", "optuna_dehazer")])
def test_each_optuna_preset_searches_keys_its_command_has(config, preset):
    cfg = _compose(config, [f"hparams_search={preset}"])
    assert cfg.hydra.sweeper._target_.endswith("OptunaSweeper") and cfg.hydra.sweeper.direction == "minimize"
    for key in cfg.hydra.sweeper.params:
        assert OmegaConf.select(cfg, key) is not None, f"{preset} searches {key}, which {config} lacks"


def test_an_optuna_search_over_the_learning_rate_keeps_its_best_trial(tiny_dataset, tmp_path):
    root, _ = tiny_dataset
    sweep = tmp_path / "sweep"
    run_cli("duvio-train", "hparams_search=optuna", "hydra.sweeper.n_trials=2", "experiment=quickstart", "trainer.max_epochs=1",
            "trainer.limit_train_batches=2", *tiny_overrides(root, tmp_path / "cache"), f"hydra.sweep.dir={sweep}", cwd=tmp_path)
    scores = {}
    for trial in (0, 1):
        lr = OmegaConf.load(sweep / str(trial) / "config.yaml").optim.lr
        checkpoint = torch.load(sweep / str(trial) / "checkpoints" / "last.ckpt", map_location="cpu", weights_only=True)
        monitored = next(c for k, c in checkpoint["callbacks"].items() if "val/loss" in k)
        scores[lr] = float(monitored["best_model_score"])
    assert len(scores) == 2 and all(1e-5 <= lr <= 3e-3 for lr in scores)  # two sampled learning rates, within the interval
    best = OmegaConf.load(sweep / "optimization_results.yaml")
    assert best.best_params["optim.lr"] == min(scores, key=scores.get)
    assert best.best_value == pytest.approx(min(scores.values()))  # the value the entrypoint returned
