"""PoseTask: trains the DU-VIO network (U-VIO without a dehazer, DU-VIO with a frozen one, or the raw and
the dehazed frame together)."""

from __future__ import annotations

import logging
from contextlib import nullcontext
from pathlib import Path

import lightning as L
import torch
from omegaconf import OmegaConf
from torch import Tensor

from duvio.config import ModelConfig, TrainConfig, absolute
from duvio.data.transforms import frame_sizes
from duvio.data.windows import mean_translation
from duvio.errors import DataFormatError, read_torch_file
from duvio.geometry import ROTATION, TRANSLATION
from duvio.models.dehazer import build_dehazer, dehaze_frames, frozen, load_dehazer
from duvio.models.derotation import euler_xyz_to_matrix, training_camera
from duvio.models.vio import DUVIONet, widen_pair_conv1
from duvio.tasks.dehaze import log_mse, temporal_l1
from duvio.tasks.schedule import check_schedule, cosine_schedules

log = logging.getLogger(__name__)

DEFAULT_ROTATION_WEIGHT = 100.0
CONV1 = "net.visual.conv1.0.weight"
TARGETS = ("per_frame", "measured")
"""What the loss compares with: the per-frame reference (interpolated between AQUALOC's measured
poses), or the measured motions between consecutive ground-truth frames."""


def pose_loss(prediction: Tensor, target: Tensor, alpha: float = DEFAULT_ROTATION_WEIGHT) -> tuple[Tensor, Tensor, Tensor]:
    """Mean over steps of ``|v_hat - v|^2 + alpha |phi_hat - phi|^2`` (metres, radians).

    Args:
        prediction: (B, T-1, 6) relative poses.
        target: (B, T-1, 6) relative poses.
        alpha: weight of the rotation term.

    Returns:
        The loss and its translation and rotation terms (before weighting).
    """
    translation = ((prediction[..., TRANSLATION] - target[..., TRANSLATION]) ** 2).sum(-1).mean()
    rotation = ((prediction[..., ROTATION] - target[..., ROTATION]) ** 2).sum(-1).mean()
    return translation + alpha * rotation, translation, rotation


def vector_to_matrix(vector: Tensor) -> Tensor:
    """(..., 6) pose vectors -> (..., 4, 4) poses, the convention of :mod:`duvio.geometry` (differentiable)."""
    pose = torch.zeros(*vector.shape[:-1], 4, 4, dtype=vector.dtype, device=vector.device)
    pose[..., :3, :3] = euler_xyz_to_matrix(vector[..., ROTATION])
    pose[..., :3, 3] = vector[..., TRANSLATION]
    pose[..., 3, 3] = 1.0
    return pose


def _frame_poses(steps: Tensor) -> Tensor:
    """(B, T-1, 4, 4) consecutive relative poses -> (B, T, 4, 4) poses of every frame in the first one's frame."""
    poses = [torch.eye(4, dtype=steps.dtype, device=steps.device).expand(steps.shape[0], 4, 4)]
    for k in range(steps.shape[1]):
        poses.append(poses[-1] @ steps[:, k])
    return torch.stack(poses, dim=1)


def measured_pose_loss(
    prediction: Tensor, target: Tensor, measured: Tensor, alpha: float = DEFAULT_ROTATION_WEIGHT
) -> tuple[Tensor, Tensor, Tensor]:
    """The predictions chained between consecutive measured frames of each window, against the measured motion.

    The per-frame targets chain exactly to the measured relative pose between two ground-truth frames
    (the interpolated reference passes through the measured poses), so the in-between interpolation
    never enters the loss. Rotation error: ``|R_hat - R|_F^2 / 2`` (the squared angle for small angles).

    Args:
        prediction: (B, T-1, 6) relative poses.
        target: (B, T-1, 6) per-frame relative poses.
        measured: (B, T) True on frames with a measured pose.
        alpha: weight of the rotation term.

    Returns:
        The loss and its translation and rotation terms, means over the measured intervals (zero
        when a batch has none).
    """
    pairs = []
    for b in range(prediction.shape[0]):
        frames = measured[b].nonzero().flatten().tolist()
        pairs += [(b, i, j) for i, j in zip(frames[:-1], frames[1:])]
    if not pairs:
        zero = prediction.sum() * 0.0
        return zero, zero, zero
    batch, start, end = (torch.tensor(column, device=prediction.device) for column in zip(*pairs))
    motions = []
    for poses in (_frame_poses(vector_to_matrix(prediction)), _frame_poses(vector_to_matrix(target))):
        motions.append(torch.linalg.inv(poses[batch, start]) @ poses[batch, end])  # frame i -> frame j
    estimate, reference = motions
    translation = ((estimate[:, :3, 3] - reference[:, :3, 3]) ** 2).sum(-1).mean()
    rotation = ((estimate[:, :3, :3] - reference[:, :3, :3]) ** 2).sum((-2, -1)).mean() / 2
    return translation + alpha * rotation, translation, rotation


class PoseTask(L.LightningModule):
    """The pose network, its loss and optimiser.

    Args:
        model: :class:`~duvio.config.ModelConfig` fields.
        lr: Adam learning rate (paper: 1e-6).
        betas: Adam betas (paper: 0.9, 0.999).
        weight_decay: Adam weight decay.
        alpha: rotation weight of the loss (VS-VIO: 100).
        schedule: ``constant`` or ``cosine`` (per step, down to ``lr * final_lr_ratio``).
        final_lr_ratio: end of the cosine schedule, relative to ``lr``.
        dehazer: spec of a dehazer in front of the encoder (``None``: U-VIO); its weights come with
            the checkpoint, or from :func:`duvio.models.dehazer.load_dehazer` for a new run.
        dehazer_training: ``{"lr", "fidelity_weight", "temporal_weight"}`` to train the dehazer through
            the pose loss (its own learning-rate group; the anchor ``fidelity_weight`` * (log-MSE to the
            clean frames + ``temporal_weight`` * the temporal term) needs the batch's ``clean_frames``);
            ``None``: the dehazer stays frozen.
        frames: ``{"image_size", "cache_size"}`` of the training data (:func:`duvio.data.transforms.frame_sizes`),
            so that evaluation prepares frames alike.
        target: one of :data:`TARGETS` for training (validation always uses ``per_frame``, so that
            runs with either target are compared on one loss).
        keep_raw: the encoder sees the raw frame and the dehazed one stacked (two channels a frame),
            not the dehazed one alone; :meth:`load_network_weights` from a one-channel network starts the
            dehazed channel's filters at zero, so the run starts as that network and learns how much of
            the dehazed frame to read.
        vision_anchor: weight, in training, of :meth:`vision_gap` (the fused translation's squared
            distance to the vision-only answer of the same windows): the inertial path moves the answer
            only as far as it pays on the training data, so an IMU unlike training's moves it little.
            0: off (the paper's loss).
    """

    def __init__(
        self,
        model: dict,
        lr: float = 1e-6,
        betas: tuple[float, float] = (0.9, 0.999),
        weight_decay: float = 0.0,
        alpha: float = DEFAULT_ROTATION_WEIGHT,
        dehazer: dict | None = None,
        schedule: str = "constant",
        final_lr_ratio: float = 0.01,
        frames: dict | None = None,
        target: str = "per_frame",
        dehazer_training: dict | None = None,
        keep_raw: bool = False,
        vision_anchor: float = 0.0,
    ) -> None:
        super().__init__()
        check_schedule(schedule)
        if vision_anchor < 0:
            raise ValueError(f"optim.vision_anchor must be >= 0, got {vision_anchor}")
        if target not in TARGETS:
            raise ValueError(f"unknown optim.target {target!r}; known: {TARGETS}")
        if keep_raw and not dehazer:
            raise ValueError("dehazer.keep_raw stacks the raw frame beside the dehazed one: it needs dehazer.checkpoint")
        self.save_hyperparameters()
        widths = {k: v for k, v in model.items() if k != "image_size"}  # files before 0.2 kept the size here too
        self.frames = dict(frames) if frames else {"image_size": list(model["image_size"]), "cache_size": None}
        self.net = DUVIONet(ModelConfig(**widths), self.frames["image_size"], frame_channels=2 if keep_raw else 1)
        self.dehazer = build_dehazer(dehazer) if dehazer else None
        if self.dehazer is not None and dehazer_training is None:
            frozen(self.dehazer)
        self.register_buffer("train_mean_translation", torch.zeros(3))

    @classmethod
    def from_config(cls, cfg: TrainConfig) -> PoseTask:
        """The task of a ``duvio-train`` config: ``model`` and ``optim`` as they are, the data's frame
        sizes, the dehazer's weights loaded when one is given, and ``init_from``'s network weights."""
        spec, dehazer = load_dehazer(absolute(cfg.dehazer.checkpoint)) if cfg.dehazer.checkpoint else (None, None)
        optim = OmegaConf.to_container(cfg.optim, resolve=True)
        training = {k: cfg.dehazer[k] for k in ("lr", "fidelity_weight", "temporal_weight")} if cfg.dehazer.trainable else None
        task = cls(model=OmegaConf.to_container(cfg.model, resolve=True), dehazer=spec, dehazer_training=training,
                   frames=frame_sizes(cfg.data), keep_raw=cfg.dehazer.keep_raw, **{**optim, "betas": tuple(optim["betas"])})
        if dehazer is not None and cfg.dehazer.start == "trained":  # identity: the architecture's own start
            task.dehazer.load_state_dict(dehazer.state_dict())
        if cfg.init_from:
            task.load_network_weights(absolute(cfg.init_from))
        return task

    @classmethod
    def from_checkpoint(cls, path: str | Path) -> tuple[PoseTask, dict]:
        """A ``duvio-train`` (or released) checkpoint's task, on the CPU, and the checkpoint's contents.

        Raises:
            DataFormatError: an empty, truncated or foreign file, in one line naming it.
        """
        checkpoint = read_torch_file(path, "checkpoint")  # fails in one line on a bad file, runs no code
        if not isinstance(checkpoint, dict) or "hyper_parameters" not in checkpoint:
            raise DataFormatError(f"{path}: not a duvio-train checkpoint (no hyper_parameters)")
        return cls.load_from_checkpoint(path, map_location="cpu", weights_only=True), checkpoint

    def load_network_weights(self, path: Path) -> None:
        """Starts from the network weights of another run's checkpoint (nothing else of it); a one-channel
        network's first filters are widened for ``keep_raw`` (:func:`~duvio.models.vio.widen_pair_conv1`)."""
        checkpoint = read_torch_file(path, "init_from checkpoint")
        if not isinstance(checkpoint, dict) or not isinstance(checkpoint.get("state_dict"), dict):
            raise DataFormatError(f"{path}: not a Lightning checkpoint (no state_dict)")
        weights = {k: v for k, v in checkpoint["state_dict"].items() if k.startswith("net.")}
        own = self.state_dict()
        first = weights.get(CONV1)
        if first is not None and own[CONV1].shape[1] != first.shape[1] and first.shape[1] == 2:
            weights[CONV1] = widen_pair_conv1(first, self.net.frame_channels)
        mismatched = [k for k, v in weights.items() if k not in own or own[k].shape != v.shape]
        if mismatched or not weights:
            raise ValueError(f"{path}: its network does not match this config's model (first mismatch: {(mismatched or ['no net.* weights'])[0]})")
        self.load_state_dict(weights, strict=False)
        log.info(f"started from the weights of {path} (optimiser and schedule start afresh)")

    def on_fit_start(self) -> None:
        """Records the training split's mean translation per frame pair (the ``mean_motion`` baseline),
        and, with ``model.derotate``, its camera."""
        train = getattr(self.trainer.datamodule, "datasets", {}).get("train")
        if train is not None and hasattr(train, "targets"):
            self.train_mean_translation.copy_(torch.from_numpy(mean_translation(train.targets)))
        if self.net.config.derotate and train is not None:
            self.net.set_camera(training_camera(train.names, train.calibrations))

    @property
    def trains_dehazer(self) -> bool:
        """Whether the dehazer in front learns with the pose network (end to end)."""
        return self.dehazer is not None and self.hparams.get("dehazer_training") is not None

    def train(self, mode: bool = True) -> PoseTask:
        super().train(mode)
        if self.dehazer is not None and not self.trains_dehazer:
            self.dehazer.eval()
        return self

    def dehaze(self, frames: Tensor, previous: Tensor | None = None) -> Tensor:
        """(B, T, 1, H, W) -> the frames the encoder sees (B, T, C, H, W): through the dehazer, if any,
        and with ``keep_raw`` the raw frame first and the dehazed one second (C = 2). A dehazer that reads
        the previous frame gets ``previous`` (B, 1, H, W), the raw frame before the first (``None``: a
        window of its own water, whose first frame stands for its own predecessor)."""
        if self.dehazer is None:
            return frames
        with nullcontext() if self.trains_dehazer else torch.no_grad():
            dehazed = dehaze_frames(self.dehazer, frames, previous)
        return torch.cat([frames, dehazed], dim=2) if self.hparams.get("keep_raw") else dehazed

    def forward(self, frames: Tensor, imu: Tensor, state=None, modality: str = "both", gyro_rotation: Tensor | None = None):
        """See :meth:`duvio.models.vio.DUVIONet.forward`."""
        return self.net(self.dehaze(frames), imu, state, modality, gyro_rotation)

    def fidelity(self, seen: Tensor, clean: Tensor) -> Tensor:
        """The end-to-end dehazer's anchor: log-MSE of the frames the encoder sees to the clean frames,
        plus ``temporal_weight`` times the temporal term over consecutive frames.

        Shape:
            seen, clean: (B, T, 1, H, W) -> a scalar.
        """
        first, second = (t.flatten(0, 1) for t in (seen[:, :-1], seen[:, 1:]))
        clean_first, clean_second = (t.flatten(0, 1) for t in (clean[:, :-1], clean[:, 1:]))
        temporal = temporal_l1(first, second, clean_first, clean_second)
        return log_mse(seen.flatten(0, 1), clean.flatten(0, 1)) + self.hparams.dehazer_training["temporal_weight"] * temporal

    def vision_gap(self, seen: Tensor, imu: Tensor, gyro_rotation: Tensor | None = None) -> tuple[Tensor, Tensor]:
        """The fused prediction of a batch and the mean squared distance (m^2 a frame pair) of its
        translation to the vision-only prediction of the same windows: the same features and, on a CPU,
        the same dropout masks; that prediction is a fixed target (no gradient). Windows that modality
        dropout leaves with one modality do not count.

        Shape:
            - seen: (B, T, C, H, W) the frames the encoder sees; imu: (B, T-1, window, 6).
            - Output: (B, T-1, 6) and a scalar.
        """
        visual, inertial = self.net.encode(seen, imu, gyro_rotation)
        keep_visual, keep_inertial = self.net.modality_masks(seen.shape[0], "both", visual)
        with torch.no_grad(), torch.random.fork_rng(devices=[visual.device] if visual.device.type == "cuda" else []):
            vision, _ = self.net.decode(visual, inertial, keep_visual, torch.zeros_like(keep_inertial), None, gyro_rotation)
        fused, _ = self.net.decode(visual, inertial, keep_visual, keep_inertial, None, gyro_rotation)
        both = (keep_visual * keep_inertial).flatten().float()
        gap = ((fused[..., TRANSLATION] - vision[..., TRANSLATION]).float() ** 2).sum(-1).mean(-1)
        return fused, (gap * both).sum() / both.sum().clamp_min(1.0)

    def _step(self, batch: dict, split: str) -> Tensor:
        seen = self.dehaze(batch["frames"])
        anchored = split == "train" and self.hparams.vision_anchor > 0
        if anchored:
            prediction, gap = self.vision_gap(seen, batch["imu"], batch.get("gyro_rotation"))
        else:
            prediction, _ = self.net(seen, batch["imu"], None, "both", batch.get("gyro_rotation"))
        if split == "train" and self.hparams.target == "measured":
            loss, translation, rotation = measured_pose_loss(prediction.float(), batch["target"], batch["measured"], self.hparams.alpha)
        else:
            loss, translation, rotation = pose_loss(prediction.float(), batch["target"], self.hparams.alpha)
        size = batch["frames"].shape[0]
        if anchored:
            self.log("train/vision_gap", gap, batch_size=size)
            loss = loss + self.hparams.vision_anchor * gap
        if self.trains_dehazer and "clean_frames" in batch:
            fidelity = self.fidelity(seen[:, :, -1:], batch["clean_frames"])  # the dehazed channel
            self.log(f"{split}/fidelity", fidelity, batch_size=size, sync_dist=split != "train")
            loss = loss + self.hparams.dehazer_training["fidelity_weight"] * fidelity
        self.log(f"{split}/loss", loss, prog_bar=True, batch_size=size, sync_dist=split != "train")
        self.log(f"{split}/trans_mse", translation, batch_size=size, sync_dist=split != "train")
        self.log(f"{split}/rot_mse", rotation, batch_size=size, sync_dist=split != "train")
        return loss

    def training_step(self, batch: dict, batch_idx: int) -> Tensor:
        return self._step(batch, "train")

    def validation_step(self, batch: dict, batch_idx: int) -> Tensor:
        return self._step(batch, "val")

    def configure_optimizers(self):
        groups = [{"params": list(self.net.parameters()), "lr": self.hparams.lr}]
        if self.trains_dehazer and any(True for _ in self.dehazer.parameters()):
            groups.append({"params": list(self.dehazer.parameters()), "lr": self.hparams.dehazer_training["lr"]})
        optimizer = torch.optim.Adam(groups, betas=tuple(self.hparams.betas), weight_decay=self.hparams.weight_decay)
        if self.hparams.schedule == "constant":
            return optimizer
        (schedule,) = cosine_schedules([optimizer], int(self.trainer.estimated_stepping_batches), self.hparams.final_lr_ratio)
        return {"optimizer": optimizer, "lr_scheduler": {"scheduler": schedule, "interval": "step"}}
