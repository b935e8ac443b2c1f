"""LightningDataModules: VIO windows for the pose network, (degraded, clean) pairs for the dehazer.

Frames travel to the device as uint8 and are converted, resized and degraded there, in
``on_after_batch_transfer``, each split with its own scenario. Training draws fresh degradations
from the global generator (seeded by Lightning); validation and test degradations are seeded per
window (per frame for the dehazer), so every evaluation of the same data sees the same frames.
"""

from __future__ import annotations

import logging
from pathlib import Path

import lightning as L
import numpy as np
import torch
from lightning.pytorch.trainer.states import RunningStage
from torch import Tensor, nn
from torch.utils.data import ConcatDataset, DataLoader, Dataset

from duvio.config import DEHAZER_TEST_IMAGES, DataConfig, ScenarioConfig, WaterConfig, absolute
from duvio.data.cache import FrameCache
from duvio.data.imu_augment import RandomImuErrors
from duvio.data.natural import NATIVE_FRAME_SIZE, NATURAL_TEST, NATURAL_TRAIN, NaturalFrames
from duvio.data.records import open_source
from duvio.data.sync import SyncedSequence, read_synchronized
from duvio.data.transforms import (
    appearance_jitter,
    degradation_seed,
    degradation_size,
    resize_frames,
    seeded,
    to_network_input,
)
from duvio.data.windows import Frames, PoseWindows, TrainingOrder
from duvio.errors import DataFormatError
from duvio.scenarios import build_scenario, changes_frames, degrade_with_snow_share, draws_name

log = logging.getLogger(__name__)

SPLITS = ("train", "val", "test")
STAGE_SPLITS = {"fit": ("train", "val"), "validate": ("val",), "test": ("test",), None: SPLITS}
"""The splits each Lightning stage needs."""


class SequenceStore:
    """Synchronised sequences and frame caches of one dataset.

    Args:
        data: the data config.
        progress: show progress bars while caching.
    """

    def __init__(self, data: DataConfig, progress: bool = True) -> None:
        self.data = data
        self.root = absolute(data.root)
        self.source = open_source(data)
        self.cache = FrameCache(absolute(data.cache_dir))
        self.progress = progress

    def require(self, numbers: list[int]) -> None:
        """Fails naming the sequences that are not in the dataset (generating them is the synthetic
        source's business: :func:`duvio.synth.on_demand.ensure_sequences`)."""
        present = set(self.source.available()) if self.root.is_dir() else set()
        missing = sorted(set(numbers) - present)
        if missing:
            raise DataFormatError(f"{self.root}: sequences {missing} not found (set data.root to the dataset's folder; it has {sorted(present)})")

    def load(self, numbers: list[int]) -> list[SyncedSequence]:
        """The sequences, validated and synchronised, with ``data.fraction`` applied."""
        return [read_synchronized(self.source, n).head(self.data.fraction) for n in numbers]

    def frame_size(self, native: tuple[int, int], degraded: bool = False) -> tuple[int, int] | None:
        """(W, H) frames of ``native`` size are kept at: ``data.cache_size`` (``None``: native); for
        frames that a scenario will degrade (``degraded``), at least :func:`~duvio.data.transforms.degradation_size`."""
        size = tuple(self.data.cache_size) if self.data.cache_size else None
        if degraded and size is not None:
            image_size = (int(self.data.image_size[0]), int(self.data.image_size[1]))
            work = degradation_size(image_size, native)
            size = (max(size[0], work[0]), max(size[1], work[1]))
        return size

    def cache_path(self, sequence: SyncedSequence, degraded: bool = False) -> Path:
        """The sequence's frame cache (built on first use), at :meth:`frame_size`."""
        resolution = tuple(sequence.calibration.resolution)
        native = resolution if self.data.check_frame_size else None
        return self.cache.ensure(sequence.images, self.frame_size(resolution, degraded), progress=self.progress, native=native)


class _DeviceTransformDataModule(L.LightningDataModule):
    """Shared plumbing: the store, the datasets, the loaders and the current split."""

    def __init__(self, data: DataConfig, progress: bool = True, seed: int = 0) -> None:
        super().__init__()
        self.data = data
        order_seed = getattr(data, "order_seed", None)
        self.order_seed = int(seed if order_seed is None else order_seed)
        self.store = SequenceStore(data, progress)
        self.image_size = (int(data.image_size[0]), int(data.image_size[1]))
        self.appearance = appearance_jitter(data.appearance) if data.appearance else None
        self.datasets: dict[str, Dataset] = {}
        self.order: TrainingOrder | None = None
        self.next_epoch = 0
        self.time_reversal = 0.0

    def working_size(self, frames: Tensor, degrades: bool) -> tuple[int, int]:
        """(W, H) to convert uint8 (..., H, W) ``frames`` at: the network's size, or the larger
        :func:`~duvio.data.transforms.degradation_size` when they are to be degraded."""
        if not degrades:
            return self.image_size
        return degradation_size(self.image_size, (int(frames.shape[-1]), int(frames.shape[-2])))

    def current_split(self) -> str:
        """``train``, ``val`` or ``test``, from the attached trainer's stage."""
        stage = self.trainer.state.stage if self.trainer is not None else None
        if stage == RunningStage.TRAINING:
            return "train"
        if stage in (RunningStage.VALIDATING, RunningStage.SANITY_CHECKING):
            return "val"
        return "test"

    def _replicas(self) -> dict:
        """DDP world size and this process's rank (one process without a trainer)."""
        trainer = self.trainer
        return {"num_replicas": trainer.world_size if trainer else 1, "rank": trainer.global_rank if trainer else 0}

    def training_order(self, dataset: Dataset) -> TrainingOrder:
        """The training split's sampler: shuffled by ``(order_seed, epoch)``, so that resuming is exact."""
        self.order = TrainingOrder(dataset, self.order_seed, self.time_reversal, self.next_epoch, **self._replicas())
        return self.order

    def state_dict(self) -> dict:
        """What a checkpoint keeps: the epoch the training order serves next."""
        return {"next_epoch": self.order.next_epoch if self.order is not None else self.next_epoch}

    def load_state_dict(self, state_dict: dict) -> None:
        self.next_epoch = int(state_dict["next_epoch"])

    def _loader(self, split: str, shuffle: bool, batch_size: int | None = None) -> DataLoader:
        workers = self.data.num_workers
        dataset = self.datasets[split]
        return DataLoader(
            dataset,
            batch_size=batch_size or self.data.batch_size,
            sampler=self.training_order(dataset) if shuffle else None,
            num_workers=workers,
            persistent_workers=workers > 0,
            pin_memory=torch.cuda.is_available(),
            generator=torch.Generator().manual_seed(self.order_seed),  # worker seeds, not drawn from the global generator
        )

    def on_after_batch_transfer(self, batch: dict, dataloader_idx: int) -> dict:
        return self.prepare_batch(batch, self.current_split())

    def prepare_batch(self, batch: dict, split: str) -> dict:
        raise NotImplementedError


class PoseDataModule(_DeviceTransformDataModule):
    """VIO windows split by sequence.

    Batches on the device: ``frames`` (B, T, 1, H, W) float in [0, 1] at ``data.image_size``
    (training frames jittered in appearance first, ``data.appearance``), degraded by the split's scenario
    (training IMU windows given random errors, ``data.imu_augmentation``); ``imu`` (B, T-1, 11, 6); ``target`` (B, T-1, 6); ``gyro_rotation`` (B, T-1, 3);
    ``sequence``, ``start``, ``window``; with ``keep_clean``, training batches also hold ``clean_frames``,
    the same frames before the scenario. Training windows start every ``data.stride`` frames and are shuffled; validation and
    test windows share their end frames (stride ``seq_len - 1``), in order, and cover each sequence.

    Args:
        data: the data config.
        scenario: the per-split scenarios.
        progress: show progress bars while caching.
        splits: the splits this module serves (only their sequences are prepared).
        water: the ``turbid`` scenario's ranges (``None``: the defaults).
        keep_clean: keep the training frames before degradation (an end-to-end dehazer's anchor).
        seed: the run's seed: the training order's unless ``data.order_seed`` is set.
    """

    def __init__(
        self,
        data: DataConfig,
        scenario: ScenarioConfig,
        progress: bool = True,
        splits: tuple[str, ...] = SPLITS,
        water: WaterConfig | None = None,
        keep_clean: bool = False,
        seed: int = 0,
    ) -> None:
        super().__init__(data, progress, seed)
        self.keep_clean = keep_clean
        unknown = set(splits) - set(SPLITS)
        if unknown:
            raise ValueError(f"unknown splits {sorted(unknown)}; known: {SPLITS}")
        self.splits = tuple(splits)
        self.scenario_config = scenario
        self.scenarios = {split: build_scenario(getattr(scenario, split), scenario.severity, water) for split in SPLITS}
        self.time_reversal = data.time_reversal
        self.imu_errors = RandomImuErrors(data.imu_augmentation) if data.imu_augmentation else None

    @classmethod
    def test_split(
        cls, data: DataConfig, scenario: ScenarioConfig, progress: bool = True, water: WaterConfig | None = None
    ) -> PoseDataModule:
        """The test split alone, prepared and set up (what an evaluation reads)."""
        module = cls(data, scenario, progress, splits=("test",), water=water)
        module.prepare_data()
        module.setup("test")
        return module

    def prepare_data(self) -> None:
        self.store.require(sorted({n for split in self.splits for n in getattr(self.data, f"{split}_sequences")}))
        for split in self.splits:
            for sequence in self.store.load(list(getattr(self.data, f"{split}_sequences"))):
                self.store.cache_path(sequence, changes_frames(self.scenarios[split]))

    def setup(self, stage: str | None = None) -> None:
        for split in STAGE_SPLITS[stage]:
            if split in self.splits and split not in self.datasets:
                self.datasets[split] = self.windows(split)

    def windows(self, split: str) -> PoseWindows:
        """The split's windows (training stride for ``train``, covering windows otherwise)."""
        numbers = list(getattr(self.data, f"{split}_sequences"))
        sequences = self.store.load(numbers)
        paths = [self.store.cache_path(s, changes_frames(self.scenarios[split])) for s in sequences]
        seq_len = self.data.seq_len
        if split == "train":
            return PoseWindows(sequences, paths, seq_len, self.data.stride)
        return PoseWindows(sequences, paths, seq_len, seq_len - 1, include_tail=True)

    def train_dataloader(self) -> DataLoader:
        return self._loader("train", shuffle=True)

    def val_dataloader(self) -> DataLoader:
        return self._loader("val", shuffle=False, batch_size=1)

    def test_dataloader(self) -> DataLoader:
        return self._loader("test", shuffle=False, batch_size=1)

    def prepare_batch(self, batch: dict, split: str) -> dict:
        """Converts, degrades and resizes a batch that is already on its device (degraded at
        :func:`~duvio.data.transforms.degradation_size`, then resized to ``data.image_size``)."""
        scenario = self.scenarios[split]
        frames = to_network_input(batch["frames"], self.working_size(batch["frames"], changes_frames(scenario)))
        scenario_name, seed = getattr(self.scenario_config, split), self.scenario_config.seed
        if split == "train":
            if self.appearance is not None:
                frames = self.appearance(frames)
            if self.keep_clean:
                batch = {**batch, "clean_frames": resize_frames(frames, self.image_size)}
            frames = scenario(frames)
            if self.imu_errors is not None:
                batch = {**batch, "imu": self.imu_errors(batch["imu"])}
        else:
            names, draws = self.datasets[split].names, draws_name(scenario, scenario_name)
            frames = torch.cat(
                [
                    seeded(scenario, frames[b : b + 1], degradation_seed(seed, draws, names[int(s)], int(start)))
                    for b, (s, start) in enumerate(zip(batch["sequence"], batch["start"]))
                ]
            )
        return {**batch, "frames": resize_frames(frames, self.image_size)}


class DehazeDataModule(_DeviceTransformDataModule):
    """(degraded, clean) frame pairs made on the device from the same frames and scenarios.

    The dehazer learns from the frames of the pose training and validation sequences (the pose test
    sequences stay unseen): the first ``train_fraction`` of each sequence trains it, the rest after a
    gap of ``gap_frames`` validates it, so the two share no frame. The test split is every
    ``test_every``-th frame of the test sequences. Each frame is degraded by one of ``scenarios``
    (frame ``i`` by ``scenarios[i % len(scenarios)]``).

    Batches on the device: ``degraded`` and ``clean`` (B, 1, H, W) in [0, 1], ``scenario`` (B,) index
    into ``scenarios``, and ``index``, ``sequence``, ``row`` (see :class:`duvio.data.windows.Frames`).

    Args:
        data: the data config (``batch_size`` counts frames here).
        scenarios: the disturbances to undo.
        severity: their severity (``None``: paper defaults).
        seed: seeds the validation and test degradations, and the training order unless ``data.order_seed``
            is set.
        train_fraction: share of each sequence used for training (paper: 80 % of all images).
        gap_frames: frames left out between the training and validation parts.
        test_every: frame step on the test sequences.
        progress: show progress bars while caching.
        stages: the Lightning stages it serves (only their sequences are prepared).
        water: the ``turbid`` scenario's ranges (``None``: the defaults).
        next_frame: each frame also comes with the one after it, both degraded as one window (one
            medium, fresh noise): batches then also carry ``clean_next`` and ``degraded_next``.
        severity_range: ``(low, high)``: each training frame degraded at a severity drawn uniformly
            from it (validation and test at ``severity``); ``None``: ``severity`` throughout.
        natural_share: share of the training frames that are crops of natural photographs
            (:data:`duvio.data.natural.NATURAL_TRAIN`), added to the sequences' frames; 0: none.
        test_images: ``sequences`` (the test sequences' frames) or ``natural``
            (``natural_test_frames`` crops of the held-out :data:`duvio.data.natural.NATURAL_TEST`).
        natural_test_frames: size of the natural test split.
        snow_share: training batches also carry ``snow`` (and ``snow_next``), (B, 1, H, W): the marine snow's
            share of each degraded frame (:func:`~duvio.scenarios.degrade_with_snow_share`; zero without turbid water).
        share_noise: that share counts the sensor's noise too (what a snow remover and denoiser takes out).
    """

    def __init__(
        self,
        data: DataConfig,
        scenarios: list[str] | tuple[str, ...] = ("distortion", "turbid"),
        severity: float | None = None,
        seed: int = 0,
        train_fraction: float = 0.8,
        gap_frames: int = 10,
        test_every: int = 5,
        progress: bool = True,
        stages: tuple[str, ...] = ("fit", "test"),
        water: WaterConfig | None = None,
        next_frame: bool = False,
        severity_range: tuple[float, float] | None = None,
        natural_share: float = 0.0,
        test_images: str = "sequences",
        natural_test_frames: int = 64,
        snow_share: bool = False,
        share_noise: bool = False,
    ) -> None:
        super().__init__(data, progress, seed)
        self.stages = tuple(stages)
        if not scenarios:
            raise ValueError("at least one scenario is needed")
        if not 0.0 < train_fraction < 1.0:
            raise ValueError(f"train_fraction must be in (0, 1), got {train_fraction}")
        if not 0.0 <= natural_share < 1.0:
            raise ValueError(f"natural_share must be in [0, 1), got {natural_share}")
        if test_images not in DEHAZER_TEST_IMAGES:
            raise ValueError(f"test_images={test_images!r}: expected one of {list(DEHAZER_TEST_IMAGES)}")
        self.scenario_names = list(scenarios)
        self.pair_scenarios = [build_scenario(n, severity, water) for n in self.scenario_names]
        self.degrades = any(changes_frames(s) for s in self.pair_scenarios)
        self.seed = seed
        self.train_fraction = train_fraction
        self.gap_frames = gap_frames
        self.test_every = test_every
        self.next_frame = next_frame
        self.severity_range = None if severity_range is None else (float(severity_range[0]), float(severity_range[1]))
        self.water = water
        self.natural_share = natural_share
        self.test_images = test_images
        self.natural_test_frames = natural_test_frames
        self.snow_share = snow_share
        self.share_noise = share_noise

    def _numbers(self, split: str) -> list[int]:
        if split == "test":
            return list(self.data.test_sequences) if self.test_images == "sequences" else []
        return sorted({*self.data.train_sequences, *self.data.val_sequences})

    def prepare_data(self) -> None:
        splits = [split for stage in self.stages for split in STAGE_SPLITS[stage]]
        numbers = sorted({n for split in splits for n in self._numbers(split)})
        self.store.require(numbers)
        for sequence in self.store.load(numbers):
            self.store.cache_path(sequence, self.degrades)

    def setup(self, stage: str | None = None) -> None:
        for split in STAGE_SPLITS[stage]:
            if split in self.datasets:
                continue
            if split == "test" and self.test_images == "natural":  # kept as the harbor camera's frames would be
                size = self.store.frame_size(NATIVE_FRAME_SIZE, self.degrades) or NATIVE_FRAME_SIZE
                self.datasets[split] = NaturalFrames(NATURAL_TEST, size, self.natural_test_frames, self.seed, self.next_frame)
                continue
            sequences = self.store.load(self._numbers(split))
            positions = [self._positions(s, split) for s in sequences]
            rows = [s.frame_rows[p] for s, p in zip(sequences, positions)]
            following = [s.frame_rows[p + 1] for s, p in zip(sequences, positions)] if self.next_frame else None
            if not sum(len(r) for r in rows):
                raise ValueError(
                    f"the dehazer's {split} split is empty: sequences {[s.name for s in sequences]} are too short "
                    f"for train_fraction={self.train_fraction} and gap_frames={self.gap_frames}"
                )
            caches = [self.store.cache_path(s, self.degrades) for s in sequences]
            self.datasets[split] = Frames([s.name for s in sequences], caches, rows, following)
            if split == "train" and self.natural_share > 0:
                self.datasets[split] = self._with_natural(self.datasets[split])

    def _with_natural(self, frames: Frames) -> ConcatDataset:
        """The training frames and, after them, as many natural crops as ``natural_share`` asks, at their size."""
        height, width = frames[0]["frame"].shape[-2:]
        count = round(len(frames) * self.natural_share / (1.0 - self.natural_share))
        natural = NaturalFrames(NATURAL_TRAIN, (width, height), count, self.order_seed, self.next_frame, first_index=len(frames))
        return ConcatDataset([frames, natural])

    def _positions(self, sequence: SyncedSequence, split: str) -> np.ndarray:
        """Positions in the sequence's kept frames that the split serves (each with a next frame, if wanted)."""
        count, end = len(sequence.frame_rows), int(self.next_frame)
        if split == "test":
            return np.arange(0, count - end, self.test_every)
        cut = int(round(count * self.train_fraction))
        return np.arange(0, cut - end) if split == "train" else np.arange(cut + self.gap_frames, count - end)

    def train_dataloader(self) -> DataLoader:
        return self._loader("train", shuffle=True)

    def val_dataloader(self) -> DataLoader:
        return self._loader("val", shuffle=False)

    def test_dataloader(self) -> DataLoader:
        return self._loader("test", shuffle=False)

    def prepare_batch(self, batch: dict, split: str) -> dict:
        """Makes (degraded, clean) pairs from a batch of uint8 frames already on its device (training
        frames jittered in appearance first, ``data.appearance``, so that the dehazer sees more seabed looks).

        Frames are degraded at :func:`~duvio.data.transforms.degradation_size` and then resized; the
        clean frames are resized straight from the cache, as the pose network sees them (jittered
        training frames: from the jittered larger frames), and a scenario that leaves frames alone
        pairs each clean frame with itself.
        """
        raw = batch["frame"][:, None] if "next_frame" not in batch else torch.stack([batch["frame"], batch["next_frame"]], 1)
        sensor = to_network_input(raw, self.working_size(raw, self.degrades))  # (B, T, 1, H, W)
        if split == "train" and self.appearance is not None:
            sensor = self.appearance(sensor)
            clean = resize_frames(sensor, self.image_size)
        else:
            clean = to_network_input(raw, self.image_size)
        choice = batch["index"] % len(self.pair_scenarios)
        degraded = clean.clone()
        snow = torch.zeros_like(clean) if split == "train" and self.snow_share else None

        def train_frames(scenario: nn.Module, members: Tensor | slice) -> None:
            if snow is None:
                degraded[members] = resize_frames(scenario(sensor[members]), self.image_size)
                return
            frames, share = degrade_with_snow_share(scenario, sensor[members], float(self.share_noise))
            degraded[members], snow[members] = resize_frames(frames, self.image_size), resize_frames(share, self.image_size)

        for k, scenario in enumerate(self.pair_scenarios):
            members = (choice == k).nonzero().flatten()
            if not len(members) or not changes_frames(scenario):
                continue
            if split == "train" and self.severity_range is not None:
                low, high = self.severity_range
                for m, severity in zip(members.tolist(), (low + (high - low) * torch.rand(len(members))).tolist()):
                    drawn = build_scenario(self.scenario_names[k], severity, self.water)
                    if changes_frames(drawn):  # severity 0: the clean frame itself
                        train_frames(drawn, slice(m, m + 1))
            elif split == "train":
                train_frames(scenario, members)
            else:
                names = self.datasets[split].names
                for m in members.tolist():
                    name = names[int(batch["sequence"][m])]
                    seed = degradation_seed(self.seed, draws_name(scenario, self.scenario_names[k]), name, int(batch["row"][m]))
                    degraded[m] = resize_frames(seeded(scenario, sensor[m : m + 1], seed)[0], self.image_size)
        pairs = {"clean": clean[:, 0], "degraded": degraded[:, 0], "scenario": choice}
        if raw.shape[1] == 2:
            pairs.update(clean_next=clean[:, 1], degraded_next=degraded[:, 1])
        if snow is not None:
            pairs.update(snow=snow[:, 0], **({"snow_next": snow[:, 1]} if raw.shape[1] == 2 else {}))
        return {**batch, **pairs}
