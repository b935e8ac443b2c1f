"""The DataModules: documented shapes, targets matching the reader, splits, device-side degradation."""

import pickle

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf

from duvio.config import DataConfig, ScenarioConfig
from duvio.data.datamodule import DehazeDataModule, PoseDataModule
from duvio.data.sync import IMU_WINDOW_SAMPLES, load_sequence
from duvio.data.transforms import (
    appearance_jitter,
    degradation_seed,
    degradation_size,
    resize_frames,
    seeded,
    to_network_input,
)
from duvio.errors import DataFormatError

SIZE = (96, 48)


def _data(root, tmp_path, **overrides) -> DataConfig:
    config = DataConfig(
        root=str(root), cache_dir=str(tmp_path / "cache"), train_sequences=[1], val_sequences=[7],
        test_sequences=[7], image_size=list(SIZE), batch_size=3, num_workers=0, seq_len=5, stride=2,
    )
    return OmegaConf.merge(OmegaConf.structured(config), overrides)


def _pose_module(tiny_dataset, tmp_path, **scenario) -> PoseDataModule:
    module = PoseDataModule(_data(tiny_dataset[0], tmp_path), OmegaConf.structured(ScenarioConfig(**scenario)), progress=False)
    module.prepare_data()
    module.setup()
    return module


def test_training_batches_have_the_documented_shapes_and_targets(tiny_dataset, tmp_path):
    module = _pose_module(tiny_dataset, tmp_path)
    batch = module.prepare_batch(next(iter(module.train_dataloader())), "train")
    assert batch["frames"].shape == (3, 5, 1, SIZE[1], SIZE[0]) and batch["frames"].dtype == torch.float32
    assert 0.0 <= float(batch["frames"].min()) and float(batch["frames"].max()) <= 1.0
    assert batch["imu"].shape == (3, 4, IMU_WINDOW_SAMPLES, 6)
    assert batch["target"].shape == (3, 4, 6)
    sequence = load_sequence(tiny_dataset[0], 1)
    start = int(batch["start"][0])
    np.testing.assert_allclose(batch["target"][0].numpy(), sequence.relative_poses()[start : start + 4], rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(batch["imu"][0].numpy(), sequence.imu_windows()[start : start + 4], rtol=1e-5)
    np.testing.assert_allclose(batch["gyro_rotation"][0].numpy(), sequence.gyro_rotations()[start : start + 4], rtol=1e-5, atol=1e-8)


def test_evaluation_windows_cover_each_sequence_in_order(tiny_dataset, tmp_path):
    module = _pose_module(tiny_dataset, tmp_path)
    windows = [module.datasets["test"][i] for i in range(len(module.datasets["test"]))]
    starts = [int(w["start"]) for w in windows]
    assert starts == sorted(starts) and starts[0] == 0
    lengths = [w["frames"].shape[0] for w in windows]
    assert all(s + n - 1 == nxt for s, n, nxt in zip(starts, lengths, starts[1:]))
    assert starts[-1] + lengths[-1] == load_sequence(tiny_dataset[0], 7).num_frames


def test_each_split_has_its_own_scenario_and_evaluation_repeats(tiny_dataset, tmp_path):
    module = _pose_module(tiny_dataset, tmp_path, train="original", test="turbid")
    raw = next(iter(module.test_dataloader()))
    first = module.prepare_batch(raw, "test")["frames"]
    second = module.prepare_batch(raw, "test")["frames"]
    assert torch.equal(first, second)
    clean = to_network_input(raw["frames"], SIZE)
    assert (first - clean).abs().mean() > 0.01
    assert torch.equal(module.prepare_batch(raw, "train")["frames"], clean)


def test_a_variant_that_draws_as_turbid_sees_turbids_windows_and_one_that_does_not_its_own(tiny_dataset, tmp_path, monkeypatch):
    import duvio.scenarios
    from duvio.scenarios import RandomTurbidWater, Scenario

    def variant(draws_as):
        return lambda s, w: Scenario("turbid_variant", s, [RandomTurbidWater(s, w)], draws_as=draws_as)

    monkeypatch.setitem(duvio.scenarios.SCENARIOS, "turbid_paired", variant("turbid"))
    monkeypatch.setitem(duvio.scenarios.SCENARIOS, "turbid_own", variant(None))
    frames = {}
    for name in ("turbid", "turbid_paired", "turbid_own"):
        module = _pose_module(tiny_dataset, tmp_path, test=name, severity=0.75)
        frames[name] = module.prepare_batch(next(iter(module.test_dataloader())), "test")["frames"]
    assert torch.equal(frames["turbid_paired"], frames["turbid"]), "the same water on the same windows"
    assert not torch.allclose(frames["turbid_own"], frames["turbid"], atol=1e-3), "its own name, its own draws"


def test_appearance_jitter_is_one_draw_per_window_and_only_in_training(tiny_dataset, tmp_path):
    torch.manual_seed(0)
    still = torch.rand(1, 1, 1, 8, 8).expand(4, 3, 1, 8, 8)  # four windows of three identical frames
    jittered = appearance_jitter(1.0)(still)
    assert torch.equal(jittered[:, 0], jittered[:, 1]) and torch.equal(jittered[:, 0], jittered[:, 2])
    means = jittered.mean((1, 2, 3, 4))
    assert float(means.max() - means.min()) > 0.02  # each window its own draw
    assert 0.0 <= float(jittered.min()) and float(jittered.max()) <= 1.0
    with pytest.raises(ValueError, match=r"data.appearance must be in \[0, 1\], got 1.5"):
        appearance_jitter(1.5)
    data = _data(tiny_dataset[0], tmp_path, appearance=1.0)
    module = PoseDataModule(data, OmegaConf.structured(ScenarioConfig()), progress=False)
    module.prepare_data()
    module.setup()
    raw = next(iter(module.train_dataloader()))
    clean = to_network_input(raw["frames"], SIZE)
    assert (module.prepare_batch(raw, "train")["frames"] - clean).abs().mean() > 0.01
    assert torch.equal(module.prepare_batch(raw, "test")["frames"], clean)


def test_fraction_shortens_every_split(tiny_dataset, tmp_path):
    whole, half = (PoseDataModule(OmegaConf.merge(_data(tiny_dataset[0], tmp_path), {"fraction": f}), ScenarioConfig(), progress=False)
                   for f in (1.0, 0.5))
    whole.setup()
    half.setup()
    for split, number in (("train", 1), ("val", 7), ("test", 7)):
        def end(module, split=split) -> int:  # the last frame any window of the split reaches
            return max(start + length for _, start, length in module.datasets[split].index)
        frames = load_sequence(tiny_dataset[0], number).num_frames
        assert end(half) <= round(frames / 2) < end(whole), split
    assert end(half, "test") == round(load_sequence(tiny_dataset[0], 7).num_frames / 2)  # evaluation covers its whole head


def test_loader_workers_share_the_frame_cache(tiny_dataset, tmp_path):
    module = PoseDataModule(OmegaConf.merge(_data(tiny_dataset[0], tmp_path), {"num_workers": 2}), ScenarioConfig(), progress=False)
    module.prepare_data()
    module.setup("fit")
    dataset = module.datasets["train"]
    cache_file = dataset.frames.cache_paths[0]
    assert len(pickle.dumps(dataset)) < cache_file.stat().st_size / 4, "workers get the cache's path, not its frames"
    cache = np.load(cache_file)
    batches = list(module.train_dataloader())
    seen = [int(w) for b in batches for w in b["window"]]
    assert sorted(seen) == list(range(len(dataset)))
    for batch in batches:
        for frames, window in zip(batch["frames"], batch["window"]):
            _, start, length = dataset.index[int(window)]
            np.testing.assert_array_equal(frames[:, 0].numpy(), cache[dataset.frame_rows[0][start : start + length]])
    assert isinstance(dataset.frames[0], np.memmap)


def test_missing_sequences_fail_without_synthesis(tiny_dataset, tmp_path):
    data = OmegaConf.merge(_data(tiny_dataset[0], tmp_path), {"train_sequences": [2], "generate": False})
    with pytest.raises(DataFormatError, match=r"sequences \[2\] not found"):
        PoseDataModule(data, ScenarioConfig(), progress=False).prepare_data()


def test_dehaze_pairs_and_splits(tiny_dataset, tmp_path):
    module = DehazeDataModule(_data(tiny_dataset[0], tmp_path), scenarios=["distortion", "turbid"], gap_frames=2, progress=False)
    module.prepare_data()
    module.setup()
    train, val = module.datasets["train"], module.datasets["val"]
    assert not set(train.index) & set(val.index), "train and validation share no frame"
    assert len(train) > 3 * len(val) > 0
    raw = next(iter(module.val_dataloader()))
    batch = module.prepare_batch(raw, "val")
    assert batch["clean"].shape == batch["degraded"].shape == (3, 1, SIZE[1], SIZE[0])
    torch.testing.assert_close(batch["clean"], to_network_input(raw["frame"], SIZE))
    assert (batch["degraded"] - batch["clean"]).abs().mean() > 0.01
    assert batch["scenario"].tolist() == [i % 2 for i in raw["index"].tolist()]
    assert torch.equal(module.prepare_batch(raw, "val")["degraded"], batch["degraded"])
    test_names = {module.datasets["test"].names[s] for s, _ in module.datasets["test"].index}
    assert test_names == {"h07"}


def test_the_current_split_follows_the_trainers_stage(tiny_dataset, tmp_path):
    from types import SimpleNamespace

    from lightning.pytorch.trainer.states import RunningStage

    module = PoseDataModule(_data(tiny_dataset[0], tmp_path), ScenarioConfig(), progress=False)
    assert module.current_split() == "test"  # no trainer: an evaluation
    for stage, split in ((RunningStage.TRAINING, "train"), (RunningStage.VALIDATING, "val"),
                         (RunningStage.SANITY_CHECKING, "val"), (RunningStage.TESTING, "test"), (RunningStage.PREDICTING, "test")):
        module.trainer = SimpleNamespace(state=SimpleNamespace(stage=stage))
        assert module.current_split() == split, stage


def test_the_dehazer_data_refuses_no_scenario_a_bad_fraction_and_an_empty_split(tiny_dataset, tmp_path):
    data = _data(tiny_dataset[0], tmp_path)
    with pytest.raises(ValueError, match="at least one scenario is needed"):
        DehazeDataModule(data, scenarios=[], progress=False)
    for fraction in (0.0, 1.0):
        with pytest.raises(ValueError, match=f"train_fraction must be in \\(0, 1\\), got {fraction}"):
            DehazeDataModule(data, train_fraction=fraction, progress=False)
    module = DehazeDataModule(data, gap_frames=1000, progress=False)  # the gap swallows the validation frames
    module.prepare_data()
    with pytest.raises(ValueError, match=r"the dehazer's val split is empty: sequences \['h01', 'h07'\] are too short .*gap_frames=1000"):
        module.setup("fit")


def test_scenarios_degrade_frames_at_the_sensors_resolution_then_resize(tiny_dataset, tmp_path):
    """With the cache at the network's size, a degrading split reads a larger cache (blur, snow and
    noise act on sensor pixels, SPEC §5) and resizes after the scenario; a clean split is untouched."""
    data = _data(tiny_dataset[0], tmp_path, cache_size=list(SIZE))
    module = PoseDataModule(data, OmegaConf.structured(ScenarioConfig(train="original", test="turbid")), progress=False)
    module.prepare_data()
    module.setup()
    work = degradation_size(SIZE, tuple(load_sequence(tiny_dataset[0], 7).calibration.resolution))
    assert work[0] > SIZE[0], "the tiny frames must be large enough to show it"
    assert module.datasets["test"][0]["frames"].shape[-2:] == (work[1], work[0])
    assert module.datasets["train"][0]["frames"].shape[-2:] == (SIZE[1], SIZE[0])
    raw = next(iter(module.test_dataloader()))
    batch = module.prepare_batch(raw, "test")["frames"]
    assert batch.shape[-2:] == (SIZE[1], SIZE[0])
    seed = degradation_seed(0, "turbid", "h07", int(raw["start"][0]))
    expected = resize_frames(seeded(module.scenarios["test"], to_network_input(raw["frames"], work), seed), SIZE)
    torch.testing.assert_close(batch, expected)
    degraded_small = resize_frames(seeded(module.scenarios["test"], to_network_input(raw["frames"], SIZE), seed), SIZE)
    assert (degraded_small - batch).abs().mean() > 1e-3, "degrading at the network's size is another picture"


@pytest.mark.parametrize(("image", "source", "expected"), [
    ((128, 96), (640, 512), (256, 192)),
    ((128, 64), (640, 512), (384, 192)),
    ((512, 256), (640, 512), (512, 256)),
    ((128, 96), (300, 200), (256, 192)),
    ((128, 96), (200, 150), (128, 96)),  # the frames at hand are smaller than twice the network's
])
def test_the_degradation_size_is_a_whole_multiple_of_the_network_size(image, source, expected):
    assert degradation_size(image, source) == expected


def test_dehazer_frames_come_with_the_next_frame_degraded_in_one_window(tiny_dataset, tmp_path):
    module = DehazeDataModule(_data(tiny_dataset[0], tmp_path), scenarios=["turbid", "original"], test_every=7,
                              progress=False, stages=("test",), next_frame=True)
    module.prepare_data()
    module.setup("test")
    rows = module.datasets["test"].index
    assert [r for _, r in rows][:3] == [0, 7, 14]
    raw = next(iter(module.test_dataloader()))
    batch = module.prepare_batch(raw, "test")
    torch.testing.assert_close(batch["clean_next"], to_network_input(raw["next_frame"], SIZE))
    sequence = load_sequence(tiny_dataset[0], 7)
    cache = np.load(module.datasets["test"].frames.cache_paths[0])
    assert torch.equal(raw["next_frame"][0, 0], torch.from_numpy(cache[sequence.frame_rows[1]]))
    window = torch.stack([raw["frame"][0], raw["next_frame"][0]])[None]  # h07's first frame and the next
    work = module.working_size(window, module.pair_scenarios)
    seed = degradation_seed(0, "turbid", "h07", int(raw["row"][0]))
    pair = resize_frames(seeded(module.pair_scenarios[0], to_network_input(window, work), seed), SIZE)[0]
    torch.testing.assert_close(batch["degraded"][0], pair[0])
    torch.testing.assert_close(batch["degraded_next"][0], pair[1])
    assert torch.equal(batch["degraded_next"][1], batch["clean_next"][1])  # an "original" pair: the clean frames
    last = len(sequence.frame_rows) - 1
    assert all(row < sequence.frame_rows[last] for _, row in rows), "every frame has a next one"


def test_training_frames_draw_their_severity_from_the_range_and_validation_keeps_its_own(tiny_dataset, tmp_path):
    def batch(severity_range, split="train"):
        module = DehazeDataModule(_data(tiny_dataset[0], tmp_path), scenarios=["turbid"], severity=1.0, gap_frames=2,
                                  progress=False, severity_range=severity_range)
        module.prepare_data()
        module.setup()
        loader = module.train_dataloader() if split == "train" else module.val_dataloader()
        torch.manual_seed(0)
        return module.prepare_batch(next(iter(loader)), split)

    clear = batch((0.0, 0.0))
    assert torch.equal(clear["degraded"], clear["clean"]), "severity 0: the clean frames"
    murky = batch((1.0, 1.0))
    mild = batch((0.2, 0.2))
    def error(pairs: dict) -> float:
        return float((pairs["degraded"] - pairs["clean"]).abs().mean())

    assert error(murky) > 1.5 * error(mild) > 0
    assert torch.equal(batch((0.0, 0.0), "val")["degraded"], batch(None, "val")["degraded"]), "validation at `severity`"


def test_training_frames_can_carry_the_snows_share_of_each_degraded_frame(tiny_dataset, tmp_path):
    def batch(split="train", **kwargs):
        module = DehazeDataModule(_data(tiny_dataset[0], tmp_path), scenarios=["turbid", "distortion"], severity=1.0,
                                  gap_frames=2, progress=False, next_frame=True, **kwargs)
        module.prepare_data()
        module.setup()
        loader = module.train_dataloader() if split == "train" else module.val_dataloader()
        torch.manual_seed(0)
        return module.prepare_batch(next(iter(loader)), split)

    plain, shared = batch(), batch(snow_share=True)
    assert "snow" not in plain and "snow" not in batch("val", snow_share=True), "training batches only, when asked"
    assert torch.equal(shared["degraded"], plain["degraded"]) and torch.equal(shared["degraded_next"], plain["degraded_next"])
    assert shared["snow"].shape == shared["degraded"].shape == shared["snow_next"].shape
    turbid = shared["scenario"] == 0
    assert bool(turbid.any()) and bool((~turbid).any())
    assert float(shared["snow"][turbid].max()) > 0.1 and float(shared["snow_next"][turbid].max()) > 0.1
    assert torch.equal(shared["snow"][~turbid], torch.zeros_like(shared["snow"][~turbid])), "no snow in distortion"
    ranged = batch(snow_share=True, severity_range=(0.5, 1.0))
    assert float(ranged["snow"][ranged["scenario"] == 0].max()) > 0.05
    noisy = batch(snow_share=True, share_noise=True)
    assert torch.equal(noisy["degraded"], plain["degraded"]), "the same frames, another target"
    spread = noisy["snow"][turbid] - shared["snow"][turbid]  # the sensor's noise, as the frames carry it
    assert float(spread.std()) > 1e-3 and float(spread.mean().abs()) < float(spread.std())


def test_natural_crops_join_the_dehazers_training_frames_in_their_share_and_can_be_its_test(tiny_dataset, tmp_path):
    def module(**kwargs):
        made = DehazeDataModule(_data(tiny_dataset[0], tmp_path), scenarios=["turbid"], severity=1.0, gap_frames=2,
                                progress=False, next_frame=True, **kwargs)
        made.prepare_data()
        made.setup()
        return made

    plain, mixed = module(), module(natural_share=0.25)
    synthetic = len(plain.datasets["train"])
    assert len(mixed.datasets["train"]) == synthetic + round(synthetic / 3)
    natural = mixed.datasets["train"][synthetic]
    assert natural["index"] == synthetic, "scenario choice and the training order see one index range"
    assert natural["frame"].shape == plain.datasets["train"][0]["frame"].shape
    assert len(mixed.datasets["val"]) == len(plain.datasets["val"]), "validation stays on the sequences"
    batch = mixed.prepare_batch(next(iter(mixed.train_dataloader())), "train")
    assert batch["degraded"].shape == batch["clean"].shape == (3, 1, SIZE[1], SIZE[0])

    def natural_test(**data):
        made = DehazeDataModule(_data(tiny_dataset[0], tmp_path, test_sequences=[99], **data), scenarios=["turbid"],
                                severity=1.0, progress=False, stages=("test",), next_frame=True, test_images="natural",
                                natural_test_frames=5)
        made.prepare_data()  # sequence 99 is not asked for
        made.setup("test")
        return made

    test = natural_test()
    raw = next(iter(test.test_dataloader()))
    pairs = test.prepare_batch(raw, "test")
    assert raw["frame"].shape[-2:] == (512, 640) and pairs["degraded"].shape == (3, 1, SIZE[1], SIZE[0])
    again = test.prepare_batch(next(iter(test.test_dataloader())), "test")
    assert torch.equal(pairs["degraded"], again["degraded"]), "the natural test is seeded per frame"
    width, height = degradation_size(SIZE, (640, 512))
    cached = natural_test(cache_size=list(SIZE)).datasets["test"][0]["frame"]
    assert cached.shape[-2:] == (height, width), "degraded at the size a sequence's frames would be"
    with pytest.raises(ValueError, match="natural_share"):
        DehazeDataModule(_data(tiny_dataset[0], tmp_path), natural_share=1.0)
    with pytest.raises(ValueError, match="test_images='photos'"):
        DehazeDataModule(_data(tiny_dataset[0], tmp_path), test_images="photos")


def _first_epoch(module) -> list:
    module.prepare_data()
    module.setup("fit")
    return list(module.training_order(module.datasets["train"]))


def test_the_runs_seed_orders_the_training_items_unless_data_order_seed_pins_it(tiny_dataset, tmp_path):
    """A seed sweep varies the window order and its time reversal; ``data.order_seed`` pins them."""
    data = _data(tiny_dataset[0], tmp_path, time_reversal=0.5, stride=1)
    pinned = OmegaConf.merge(data, {"order_seed": 0})
    pose = {(seed, pin): _first_epoch(PoseDataModule(d, ScenarioConfig(), progress=False, seed=seed))
            for seed, pin, d in ((0, False, data), (3, False, data), (3, True, pinned))}
    assert pose[3, False] != pose[0, False] and pose[3, True] == pose[0, False]
    assert {reverse for _, reverse in pose[3, False]} == {True, False}
    dehazer = [_first_epoch(DehazeDataModule(data, ["turbid"], seed=seed, gap_frames=2, progress=False)) for seed in (0, 3, 3)]
    assert dehazer[0] != dehazer[1] and dehazer[1] == dehazer[2]


def test_duvio_train_hands_its_seed_to_the_training_order(tiny_dataset, tmp_path, monkeypatch):
    from duvio.training import runs
    from duvio.config import compose_command
    from tests.conftest import tiny_overrides

    class Stop(Exception):
        pass

    def stop(task, module, *args, **kwargs):
        raise Stop(module.order_seed)

    monkeypatch.setattr(runs, "fit", stop)
    for overrides, expected in ((["seed=5"], 5), (["seed=5", "data.order_seed=2"], 2)):
        cfg = compose_command("train", ["experiment=quickstart", *tiny_overrides(tiny_dataset[0], tmp_path / "cache"), *overrides])
        with pytest.raises(Stop) as stopped:
            runs.train_pose(cfg, tmp_path / "run")
        assert stopped.value.args == (expected,)
