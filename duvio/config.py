"""Typed configuration schemas, registered in Hydra's ConfigStore so that a wrong key fails fast.

Relative paths in configs are resolved against the directory the command was started from.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hydra import compose, initialize_config_dir
from hydra.core.config_store import ConfigStore
from hydra.utils import to_absolute_path
from omegaconf import MISSING, DictConfig


def _conf_dir() -> Path:
    """The configs inside the installed package (``duvio/conf``, shipped in the wheel), or the
    repository's top-level ``conf/`` in a source checkout or an editable install."""
    package = Path(__file__).resolve().parent
    shipped = package / "conf"
    return shipped if (shipped / "train.yaml").is_file() else package.parent / "conf"


CONF_DIR = str(_conf_dir())
"""The one config root of every command; presets are YAML files in its groups."""
ALL_SEQUENCES = [1, 2, 3, 4, 5, 6, 7]
SYNTHETIC_ROOT = "${oc.env:DUVIO_DATA_DIR,data}/synthetic"
"""Where duvio writes its synthetic dataset by default (``duvio-synth``, ``data=synthetic``)."""


@dataclass
class SynthConfig:
    """``duvio-synth``: write a synthetic harbor dataset in the AQUALOC layout.

    Attributes:
        out_dir: parent folder of ``Harbor_sites_sequences``.
        sequences: sequence numbers to write: 1-7 surveys of increasing difficulty, 8-99 randomised
            motion (8 lateral, 9 backwards, 10 hovering with turns, 11-34 mixed, 35 and up the smooth
            families in turn: :func:`duvio.synth.trajectory.motion_character`).
        num_frames: frames per sequence; ``None`` takes each preset's own count.
        seed: fixes everything; the same seed gives the same bytes.
        trajectory: optional TUM file (camera-to-world, world z up, seabed z = 0) driving the camera.
        imu_noise: white noise and random-walk biases on the IMU.
        gt_gaps: leave the presets' gaps in the ground truth.
        seabed_texels: side of the periodic seabed tile, 4 mm texels.
        seabed_look: ``harbor`` (the presets') or ``rubble`` (dark cobbles and weed, lit from another
            side: a look to hold out from training, for generalisation checks).
        workers: rendering threads.
        progress: show progress bars.
        reuse: keep sequences already written with the same settings instead of rewriting them.
    """

    out_dir: str = SYNTHETIC_ROOT
    sequences: list[int] = field(default_factory=lambda: list(ALL_SEQUENCES))
    num_frames: int | None = None
    seed: int = 0
    trajectory: str | None = None
    imu_noise: bool = True
    gt_gaps: bool = True
    seabed_texels: int = 4096
    seabed_look: str = "harbor"
    workers: int = 2
    progress: bool = True
    reuse: bool = True


@dataclass
class DataConfig:
    """The dataset every training and evaluation command reads.

    Attributes:
        root: the dataset's folder (AQUALOC: ``Harbor_sites_sequences`` or its parent; EuRoC: a ``mav0``
            folder's parent, or a folder of such recordings).
        source: the reader of ``root``'s format, built with ``hydra.utils.instantiate(source, root=...)``
            (:class:`duvio.data.records.Source`; ``data=euroc`` picks :class:`duvio.data.euroc.EurocSource`).
        site: ``harbor`` (or ``archaeo``).
        train_sequences: sequence numbers for training (paper: h02, h04, h06).
        val_sequences: for validation (paper: h03, h05).
        test_sequences: for testing (paper: h01, h07).
        fraction: leading fraction of each sequence used (paper: one third).
        cache_dir: where decoded frames are cached.
        generate: generate missing synthetic sequences into ``root``: ``None`` (the default) only where
            ``root`` is the default synthetic location (:func:`default_synthetic_root`), ``true`` anywhere
            duvio may write, ``false`` never. Elsewhere a missing sequence is an error naming the path.
        seed: seed of that generation.
        order_seed: seed of the training order, its time-reversal draws, the loaders' workers and the
            dehazer's natural training crops; ``None`` (the default) takes the run's ``seed``, so that a
            seed sweep varies them too. Runs made before it existed used ``data.seed`` (0) at every
            seed: ``data.order_seed=0`` reproduces them.
        seq_len: frames per training window (paper: 11).
        stride: frames between the starts of training windows.
        time_reversal: probability that a training window is played backwards (frames reversed,
            targets inverted, gyro negated: :func:`duvio.data.windows.reverse_in_time`).
        appearance: strength in [0, 1] of the training windows' random gamma, gain and offset
            (:func:`duvio.data.transforms.appearance_jitter`; 0 is off).
        imu_augmentation: strength in [0, 1] of the training windows' IMU errors: bias, scale,
            extra noise and dropped samples (:mod:`duvio.data.imu_augment`; 0 is off).
        image_size: (W, H) the network sees, resized on the device (paper: 512 x 256).
        cache_size: (W, H) of the frame cache; ``None`` caches the native frames.
        check_frame_size: refuse, before caching, a frame whose size on disk differs from the calibration's
            resolution (the intrinsics hold for that size only); ``false`` resizes such frames like the
            others, for a dataset resized deliberately.
        batch_size: windows (pose) or frames (dehazer) per batch.
        num_workers: DataLoader worker processes.
    """

    root: str = MISSING
    source: dict[str, Any] = field(default_factory=lambda: {"_target_": "duvio.data.aqualoc.AqualocSource"})
    site: str = "harbor"
    train_sequences: list[int] = field(default_factory=lambda: [2, 4, 6])
    val_sequences: list[int] = field(default_factory=lambda: [3, 5])
    test_sequences: list[int] = field(default_factory=lambda: [1, 7])
    fraction: float = 1.0
    cache_dir: str = "${oc.env:DUVIO_CACHE_DIR,data/cache}"
    generate: bool | None = None
    seed: int = 0
    order_seed: int | None = None
    seq_len: int = 11
    stride: int = 1
    time_reversal: float = 0.0
    appearance: float = 0.0
    imu_augmentation: float = 0.0
    image_size: list[int] = field(default_factory=lambda: [512, 256])
    cache_size: list[int] | None = None
    check_frame_size: bool = True
    batch_size: int = 16
    num_workers: int = 2


@dataclass
class ScenarioConfig:
    """Which disturbance each split sees (names of :func:`duvio.scenarios.build_scenario`).

    Attributes:
        train: scenario of the training batches.
        val: scenario of the validation batches.
        test: scenario of the test batches.
        severity: in [0, 1] for all of them; ``None`` takes each scenario's paper default.
        seed: seeds the validation and test degradations, so that every evaluation sees the same frames.
    """

    train: str = "original"
    val: str = "original"
    test: str = "original"
    severity: float | None = None
    seed: int = 0


@dataclass
class WaterConfig:
    """The ``turbid`` scenario's water: ranges drawn per window (``[low, high]``, at severity 1 where
    a value grows with severity), group ``scenario/water`` (key ``water``). Formation model: :mod:`duvio.formation`.

    Attributes:
        altitude_m: camera altitude above the seabed.
        beta: attenuation of the direct signal, 1/m (times the severity).
        backscatter_ratio: backscatter coefficient over ``beta``.
        veil: backscatter at infinite range.
        density_contrast: relative spread of the medium's density map (0: uniform water).
        density_drift: largest drift of the density map per frame, as a fraction of the image (times the severity).
        forward_scatter: ``g``: the share ``1 - exp(-g beta d)`` of the direct signal spread by the wide PSF.
        psf_width: the wide PSF's sigma as a fraction of the image width.
        light: light level at severity 1 (``light ** severity``: 1 in clear water).
        read_std: sensor read noise before the gain (times the severity).
        shot_std: sensor shot noise before the gain, times the square root of the signal (times the severity).
        max_gain: the camera's largest auto-gain.
        snow_particles: marine snow particles per 512 x 256 frame at severity 1.
        snow_speed: the particles' common drift per frame, as a fraction of the image height.
        snow_spread: each particle's own velocity, relative to the common drift.
        snow_brightness: a particle's peak brightness at severity 1.
    """

    altitude_m: list[float] = field(default_factory=lambda: [1.5, 2.5])
    beta: list[float] = field(default_factory=lambda: [0.2, 0.4])
    backscatter_ratio: list[float] = field(default_factory=lambda: [1.0, 1.6])
    veil: list[float] = field(default_factory=lambda: [0.5, 0.85])
    density_contrast: float = 0.5
    density_drift: float = 0.01
    forward_scatter: list[float] = field(default_factory=lambda: [0.3, 0.6])
    psf_width: list[float] = field(default_factory=lambda: [0.02, 0.05])
    light: list[float] = field(default_factory=lambda: [0.3, 0.7])
    read_std: float = 0.01
    shot_std: float = 0.02
    max_gain: float = 16.0
    snow_particles: int = 250
    snow_speed: list[float] = field(default_factory=lambda: [0.002, 0.02])
    snow_spread: float = 0.3
    snow_brightness: list[float] = field(default_factory=lambda: [0.2, 0.8])


@dataclass
class ModelConfig:
    """Widths and dropout of the pose network; defaults are the paper's. Its input size is the data's
    (``data.image_size``, recorded in the checkpoint's ``frames``).

    Attributes:
        imu_window: IMU readings per frame pair, the IMU's rate over the camera's plus one (11 for
            AQUALOC's and EuRoC's 200 Hz IMU and 20 Hz camera).
        encoder_channels: output channels of the nine FlowNetS layers.
        encoder_dropout: dropout after each FlowNetS layer.
        visual_dim: visual feature size.
        inertial_channels: channels of the three Conv1d layers.
        inertial_dim: inertial feature size.
        lstm_hidden: LSTM units.
        lstm_layers: LSTM layers.
        lstm_dropout: dropout between LSTM layers.
        head_hidden: hidden width of the output MLP.
        head_dropout: dropout before the MLP.
        flownets_checkpoint: optional local FlowNetS ``.pth.tar`` to start the encoder from.
        gyro_prior: regress the rotation as a correction to the gyro-integrated rotation of each
            frame pair (not in the paper; off in its presets).
        gyro_correction: with ``gyro_prior``, learn that correction; ``False`` takes the gyro's
            rotation as it is whenever the IMU is in, and learns the rotation only for windows
            without it (modality dropout, ``vision_only``).
        modality_dropout: probability, per training window, that one modality (chosen at random) is
            switched off, so that ``vision_only`` and ``inertial_only`` are inputs the network trained on.
        fusion: ``concat`` (the paper's) or ``soft`` (VS-VIO's learned gate over the concatenated
            features, :mod:`duvio.models.fusion`).
        derotate: turn each pair's second frame back by the gyro's rotation before the visual
            encoder, so the images carry only translation (:mod:`duvio.models.derotation`; not in the
            paper). The camera is the training data's, kept in the checkpoint.
    """

    imu_window: int = 11
    encoder_channels: list[int] = field(default_factory=lambda: [64, 128, 256, 256, 512, 512, 512, 512, 1024])
    encoder_dropout: list[float] = field(default_factory=lambda: [0.2] * 8 + [0.5])
    visual_dim: int = 512
    inertial_channels: list[int] = field(default_factory=lambda: [64, 128, 256])
    inertial_dim: int = 256
    lstm_hidden: int = 1024
    lstm_layers: int = 2
    lstm_dropout: float = 0.2
    head_hidden: int = 128
    head_dropout: float = 0.2
    flownets_checkpoint: str | None = None
    gyro_prior: bool = False
    gyro_correction: bool = True
    modality_dropout: float = 0.0
    fusion: str = "concat"
    derotate: bool = False


@dataclass
class OptimConfig:
    """Adam, its schedule and the loss weight (paper: lr 1e-6, betas (0.9, 0.999), alpha 100, constant).

    Attributes:
        schedule: ``constant`` or ``cosine`` (decay to ``lr * final_lr_ratio`` over the run).
        target: ``per_frame`` (the reference on every frame, interpolated between AQUALOC's measured
            poses) or ``measured`` (the chained prediction against the measured motion between
            consecutive ground-truth frames of a window).
        vision_anchor: weight of the fused translation's squared distance to the vision-only answer in
            training (:meth:`duvio.tasks.pose.PoseTask.vision_gap`); 0: off.
    """

    lr: float = 1e-6
    betas: list[float] = field(default_factory=lambda: [0.9, 0.999])
    weight_decay: float = 0.0
    alpha: float = 100.0
    schedule: str = "constant"
    final_lr_ratio: float = 0.01
    target: str = "per_frame"
    vision_anchor: float = 0.0


@dataclass
class TrainerConfig:
    """Lightning Trainer settings (see ``lightning.Trainer``); scale out with ``strategy=ddp``.

    ``precision: auto`` (the default) trains in ``bf16-mixed`` where the device computes in bf16
    (CUDA, or a CPU with AMX / AVX-512 BF16) and in ``32-true`` elsewhere.
    """

    max_epochs: int = 20
    max_steps: int = -1
    accelerator: str = "auto"
    devices: str = "auto"
    strategy: str = "auto"
    num_nodes: int = 1
    precision: str = "auto"
    limit_train_batches: float = 1.0
    limit_val_batches: float = 1.0
    val_check_interval: float = 1.0
    log_every_n_steps: int = 10
    gradient_clip_val: float | None = None
    detect_anomaly: bool = False
    deterministic: bool = False
    enable_progress_bar: bool = True
    fast_dev_run: bool = False
    overfit_batches: float = 0.0


@dataclass
class DehazerRef:
    """A trained dehazer in front of the pose network (DU-VIO); ``checkpoint=None``: U-VIO.

    Attributes:
        checkpoint: a ``duvio-train-dehazer`` output (``dehazer.pt``), or a DU-VIO ``duvio-train`` checkpoint
            whose dehazer is taken (:func:`duvio.models.dehazer.read_dehazer`).
        trainable: fine-tune the dehazer through the pose loss (end to end), in its own learning-rate
            group, anchored to the clean frames by ``fidelity_weight`` * (log-MSE + ``temporal_weight`` *
            the temporal term); ``false``: frozen, as the paper has it.
        start: ``trained`` (the checkpoint's weights) or ``identity``: the checkpoint's architecture at
            its identity initialisation, the control of the same capacity for the end-to-end arm.
        lr: the dehazer's learning rate when trainable.
        fidelity_weight: weight of the image-fidelity anchor.
        temporal_weight: weight of the temporal term inside the anchor.
        keep_raw: the encoder sees the raw frame beside the dehazed one (two channels a frame; the
            dehazed channel's first filters start at zero from a one-channel ``init_from``, so the run
            starts as that U-VIO and learns how much of the dehazer to use); ``false``: the dehazed frame only.
    """

    checkpoint: str | None = None
    trainable: bool = False
    start: str = "trained"
    lr: float = 1e-5
    fidelity_weight: float = 0.1
    temporal_weight: float = 100.0
    keep_raw: bool = False


@dataclass
class TrainConfig:
    """``duvio-train``: the pose network on the embedded synthetic dataset or AQUALOC.

    Attributes:
        seed: fixes data order, degradations and initialisation.
        resume: continue from the run dir's ``checkpoints/last.ckpt`` when it exists.
        ckpt_path: explicit checkpoint to resume from (weights, optimiser, schedule, epoch).
        init_from: a PoseTask checkpoint whose weights start this run; its optimiser, schedule and
            epoch are not taken (fine-tuning, e.g. on AQUALOC after synthetic pretraining).
        require_dehazer: refuse to start without ``dehazer.checkpoint`` (DU-VIO presets).
        logger: Lightning loggers by name, each built by ``hydra.utils.instantiate`` with
            ``save_dir=<run dir>`` (group ``logger/``).
        callbacks: Lightning callbacks by name, built by ``hydra.utils.instantiate`` (group ``callbacks/``).
        monitor: the validation metric whose best checkpoint is kept and returned to sweepers:
            ``val/loss``, or ``val/ate_m`` / ``val/trans_rmse_m`` with ``callbacks=trajectory``.
        test_scenarios: after training, evaluate the best checkpoint on the test sequences under these
            scenarios as ``duvio-eval`` does, into the run dir (``metrics.json``, ``trajectories/``,
            TensorBoard scalars): what ``duvio-report`` reads from a sweep. Empty: no evaluation.
        water: the ``turbid`` scenario's ranges (group ``scenario/water``).
    """

    data: DataConfig = field(default_factory=DataConfig)
    scenario: ScenarioConfig = field(default_factory=ScenarioConfig)
    water: WaterConfig = field(default_factory=WaterConfig)
    model: ModelConfig = field(default_factory=ModelConfig)
    optim: OptimConfig = field(default_factory=OptimConfig)
    trainer: TrainerConfig = field(default_factory=TrainerConfig)
    dehazer: DehazerRef = field(default_factory=DehazerRef)
    seed: int = 0
    resume: bool = True
    ckpt_path: str | None = None
    init_from: str | None = None
    require_dehazer: bool = False
    logger: dict[str, Any] = field(default_factory=dict)
    callbacks: dict[str, Any] = field(default_factory=dict)
    monitor: str = "val/loss"
    test_scenarios: list[str] = field(default_factory=list)


@dataclass
class EvalConfig:
    """``duvio-eval``: a checkpoint over whole test sequences under several scenarios.

    Attributes:
        ckpt_path: the PoseTask checkpoint.
        data: the data (its ``image_size`` and ``cache_size`` are taken from the checkpoint).
        scenarios: one evaluation per scenario.
        severity: their severity (``None``: paper defaults).
        water: the ``turbid`` scenario's ranges (group ``scenario/water``).
        seed: seeds the degradations (the same seed gives the same frames).
        device: ``auto``, ``cpu`` or ``cuda``.
        bf16: bfloat16 autocast.
        progress: show progress bars.
        carry_state: carry the LSTM state from window to window (VS-VIO, the paper); ``false`` starts
            every window from a zero state, as training does.
        dehazer_checkpoint: a dehazer file (or a DU-VIO checkpoint's dehazer) put in front of the encoder instead
            of the checkpoint's own (or in front of a U-VIO checkpoint): a dehazer's effect on a network that
            never saw its output.
        time_symmetric: also play the frames backwards and average each frame pair's two motion
            estimates (twice the compute; cancels a constant bias, :func:`duvio.evaluation.trajectories.predict`):
            ``off``; ``sequence``: the whole sequence backwards (offline); ``window``: each window
            backwards on its own, from a zero state (causal, one window's latency).
    """

    ckpt_path: str = MISSING
    data: DataConfig = field(default_factory=DataConfig)
    scenarios: list[str] = field(default_factory=lambda: ["original", "distortion", "turbid"])
    severity: float | None = None
    water: WaterConfig = field(default_factory=WaterConfig)
    seed: int = 0
    device: str = "auto"
    bf16: bool = False
    progress: bool = True
    carry_state: bool = True
    dehazer_checkpoint: str | None = None
    time_symmetric: str = "off"


@dataclass
class BackboneConfig:
    """The generator's encoder (``dehazer/backbone=<name>``).

    Attributes:
        name: densenet121, resnet50, mobilenet_v2, vgg16 or vit_b_16.
        pretrained: torchvision ImageNet weights (needs network access or torch's hub cache).
        weights_path: a local torchvision state dict instead.
    """

    name: str = "densenet121"
    pretrained: bool = False
    weights_path: str | None = None


@dataclass
class DehazerConfig:
    """The GAN dehazer (pix2pix conventions by default).

    Attributes:
        backbone: the generator's encoder.
        decoder_channels: channels of the five decoder stages, coarse to fine.
        conditional: the discriminator also sees the degraded input.
        disc_width: channels of the discriminator's first layer.
        adversarial_weight: weight of the generator's adversarial term (pix2pix: 1; lower favours
            fidelity to the clean frame over plausible texture).
        l1_weight: weight of the L1 term.
        log_mse_weight: weight of the mean per-image log(MSE), a PSNR loss that counts each frame's
            error relative to its size, so that harming a clean frame costs as much as a large error
            on a murky one (0: off, pix2pix).
        perceptual_weight: weight of the VGG-16 perceptual term (0: off).
        perceptual_weights_path: local VGG-16 weights for that term.
        lr: Adam learning rate.
        betas: Adam betas.
        schedule: ``constant`` or ``cosine`` (both networks, per batch, down to ``lr * final_lr_ratio``).
        final_lr_ratio: end of the cosine schedule, relative to ``lr``.
        output: ``affine`` (a per-pixel gain and offset applied to the input, the inverse of the
            formation model), ``affine_residual`` (the same after removing a bounded noise estimate,
            so that it can denoise), ``affine_snow`` (that, with a flake layer also removed, which
            ``snow_weight`` holds to the marine snow), ``flakes`` (the flake layer alone: a snow remover that
            leaves the medium), ``residual`` (an offset only), all starting at the identity so the
            dehazer leaves what it cannot improve alone, or ``sigmoid`` (the pix2pix way).
        previous_frame: the generator also reads the frame before each frame (one body of water: the
            veil stays, the noise is new, the scene and the snow move); training pairs then come with
            their next frame, the first frame standing for its own predecessor and the second reading
            the first. In front of a pose network each window's first frame stands for its own, and
            :class:`~duvio.streaming.StreamingVIO` gives the stream's previous frame.
        temporal_weight: weight of the temporal term: the L1 between the dehazed change from a frame to the
            next and the clean change (frames degraded in one window: one medium, fresh noise); what
            odometry needs from a dehazer. Above 0, training pairs come with their next frame (0: off).
        pose_feature_weight: weight of the pose-feature term: the relative squared error between the
            visual features that the frozen encoder of ``zero_shot.checkpoint`` reads from the dehazed
            pair and from the clean pair, so the dehazer is trained for what that pose network sees
            (0: off; above 0 it needs ``zero_shot.checkpoint``, and training pairs come with their next frame).
        pose_read_weight: weight of the pose-read term: the relative squared error between the translation
            that the frozen ``zero_shot.checkpoint`` reads with its vision from the dehazed pair and from
            the clean pair, so the dehazer is paid for the motion that network reads (the same needs).
        pose_both_ways: the pose terms also read each pair reversed (second frame first), so that the
            pairs' motions cancel and moving what the network reads one way (a bias) cannot pay off.
        snow_weight: weight of the snow term: the squared error of the generator's flake layer against the
            marine snow's share of the training frames (each frame less the same window rendered without its
            snow), relative to that share (1: a layer that finds no flake), so the dehazer is taught where the flakes are (0: off; above 0
            it needs ``output: affine_snow`` or ``flakes``).
        snow_noise: the snow term's target counts the sensor's noise too (each frame less the same window rendered
            without its snow and without noise), so the flake layer learns to take out snow and noise (it needs
            ``snow_weight`` above 0).
    """

    backbone: BackboneConfig = field(default_factory=BackboneConfig)
    decoder_channels: list[int] = field(default_factory=lambda: [256, 128, 64, 32, 16])
    output: str = "affine"
    previous_frame: bool = False
    conditional: bool = True
    disc_width: int = 64
    adversarial_weight: float = 1.0
    l1_weight: float = 100.0
    log_mse_weight: float = 0.0
    perceptual_weight: float = 0.0
    perceptual_weights_path: str | None = None
    temporal_weight: float = 0.0
    pose_feature_weight: float = 0.0
    pose_read_weight: float = 0.0
    pose_both_ways: bool = False
    snow_weight: float = 0.0
    snow_noise: bool = False
    lr: float = 2e-4
    betas: list[float] = field(default_factory=lambda: [0.5, 0.999])
    schedule: str = "constant"
    final_lr_ratio: float = 0.01


@dataclass
class ZeroShotConfig:
    """The pose error a dehazer gives a pose network that never saw its output (``zero_shot``).

    Attributes:
        checkpoint: a clean-trained PoseTask checkpoint (the release:
            ``experiments/motion_from_images/uvio_motion.ckpt``); after each validation it runs over the
            whole ``data.val_sequences`` under ``scenario`` with the dehazer being trained in front and
            logs :data:`ZERO_SHOT_MONITORS` (``None``: off).
        scenario: the scenario it meets, at the run's ``seed``.
        severities: the severities it meets it at, one pass each (``None``: the run's ``severity``); the
            logged errors are means over them, and ``val/zero_shot_trans_ratio`` (each sequence's error
            over the raw frames', the mean) weighs each alike.
    """

    checkpoint: str | None = None
    scenario: str = "turbid"
    severities: list[float] | None = None


ZERO_SHOT_MONITORS = ("val/zero_shot_ate_m", "val/zero_shot_trans_rmse_m", "val/zero_shot_trans_ratio")
POSE_TERMS = ("pose_feature_weight", "pose_read_weight")
"""The dehazer's loss weights whose terms read through the pose network of ``zero_shot.checkpoint``."""

DEHAZER_TEST_IMAGES = ("sequences", "natural")
"""What a dehazer is tested on: the test sequences' frames, or held-out natural photographs."""


@dataclass
class DehazeTrainConfig:
    """``duvio-train-dehazer``: the GAN dehazer on (degraded, clean) pairs.

    Attributes:
        scenarios: the disturbances it learns to undo (``original``: clean frames, which it must leave alone).
        severity: their severity (``None``: paper defaults); validation's, with ``severity_range``.
        severity_range: ``[low, high]``: each training frame's severity drawn uniformly from it, so the
            dehazer learns clear to extreme water (``None``: ``severity`` throughout).
        water: the ``turbid`` scenario's ranges (group ``scenario/water``).
        natural_share: share of the training frames that are crops of natural photographs, beyond
            the generator's seabed (:data:`duvio.data.natural.NATURAL_TRAIN`); 0: none.
        train_fraction: share of each sequence used for training (paper: 80 % of the images).
        gap_frames: frames left out between the training and validation parts of a sequence.
        seed: fixes data order, degradations and initialisation.
        resume: continue from the run dir's ``checkpoints/last.ckpt`` when it exists.
        zero_shot: a clean-trained pose network behind the dehazer at each validation.
        monitor: the metric whose best checkpoint becomes ``dehazer.pt``: ``val/l1``, or with
            ``zero_shot.checkpoint`` one of :data:`ZERO_SHOT_MONITORS` (the dehazer that helps odometry most).
        logger: as in :class:`TrainConfig`.
        callbacks: as in :class:`TrainConfig`.
    """

    data: DataConfig = field(default_factory=DataConfig)
    trainer: TrainerConfig = field(default_factory=TrainerConfig)
    dehazer: DehazerConfig = field(default_factory=DehazerConfig)
    scenarios: list[str] = field(default_factory=lambda: ["original", "distortion", "turbid"])
    severity: float | None = None
    severity_range: list[float] | None = None
    water: WaterConfig = field(default_factory=WaterConfig)
    natural_share: float = 0.0
    train_fraction: float = 0.8
    gap_frames: int = 10
    seed: int = 0
    resume: bool = True
    zero_shot: ZeroShotConfig = field(default_factory=ZeroShotConfig)
    monitor: str = "val/l1"
    logger: dict[str, Any] = field(default_factory=dict)
    callbacks: dict[str, Any] = field(default_factory=dict)


@dataclass
class DehazeEvalConfig:
    """``duvio-eval-dehazer``: a dehazer and the classical baselines on the test sequences' frames.

    Attributes:
        ckpt_path: a dehazer file, a ``duvio-train-dehazer`` checkpoint, or a DU-VIO ``duvio-train`` checkpoint
            (its dehazer, as end-to-end training left it).
        data: the data (its ``image_size`` and ``cache_size`` are taken from the dehazer file).
        image_size: (W, H) to evaluate at instead of the size the dehazer was trained at.
        scenarios: one evaluation per scenario.
        severity: their severity (``None``: paper defaults).
        water: the ``turbid`` scenario's ranges (group ``scenario/water``).
        seed: seeds the degradations.
        test_every: frame step on the test sequences.
        images: ``sequences`` (every ``test_every``-th frame of ``data.test_sequences``) or ``natural``
            (crops of held-out natural photographs, :data:`duvio.data.natural.NATURAL_TEST`).
        device: ``auto``, ``cpu`` or ``cuda``.
    """

    ckpt_path: str = MISSING
    data: DataConfig = field(default_factory=DataConfig)
    image_size: list[int] | None = None
    scenarios: list[str] = field(default_factory=lambda: ["original", "distortion", "turbid"])
    severity: float | None = None
    water: WaterConfig = field(default_factory=WaterConfig)
    seed: int = 0
    test_every: int = 5
    images: str = "sequences"
    device: str = "auto"


def _require(ok: bool, key: str, value: Any, allowed: str) -> None:
    if not ok:
        raise ValueError(f"{key}={value!r} is out of range: allowed {allowed}")


def _check_size(key: str, size: Any) -> None:
    ok = size is not None and len(size) == 2 and all(isinstance(v, int) and v >= 32 and v % 32 == 0 for v in size)
    _require(ok, key, None if size is None else list(size), "[W, H], each a multiple of 32 (the encoders halve the frames 5-6 times)")


def check_data(data: DataConfig) -> None:
    """Fails in one line naming the key when a data value is out of range, before any data is read."""
    _require(data.seq_len >= 2, "data.seq_len", data.seq_len, "2 or more (a window needs one frame pair)")
    _require(data.stride >= 1, "data.stride", data.stride, "1 or more")
    _require(data.batch_size >= 1, "data.batch_size", data.batch_size, "1 or more")
    _require(data.num_workers >= 0, "data.num_workers", data.num_workers, "0 or more")
    _require(0.0 < data.fraction <= 1.0, "data.fraction", data.fraction, "in (0, 1]")
    _require(0.0 <= data.time_reversal <= 1.0, "data.time_reversal", data.time_reversal, "in [0, 1]")
    _require(0.0 <= data.appearance <= 1.0, "data.appearance", data.appearance, "in [0, 1]")
    _require(0.0 <= data.imu_augmentation <= 1.0, "data.imu_augmentation", data.imu_augmentation, "in [0, 1]")
    _check_size("data.image_size", data.image_size)
    if data.cache_size is not None:
        _check_size("data.cache_size", data.cache_size)
    for split in ("train", "val", "test"):
        numbers = list(getattr(data, f"{split}_sequences"))
        _require(bool(numbers) and all(n >= 1 for n in numbers), f"data.{split}_sequences", numbers, "a non-empty list of sequence numbers (1 or more)")


def check_water(water: WaterConfig) -> None:
    """Fails in one line naming the key when a ``water`` range or value is out of range."""
    bounds = {"altitude_m": (0.0, None), "beta": (0.0, None), "backscatter_ratio": (0.0, None), "veil": (0.0, 1.0),
              "forward_scatter": (0.0, None), "psf_width": (0.0, 0.25), "light": (0.0, 1.0), "snow_speed": (0.0, 1.0),
              "snow_brightness": (0.0, 1.0)}
    for key, (low, high) in bounds.items():
        value = list(getattr(water, key))
        ok = len(value) == 2 and low <= value[0] <= value[1] and (high is None or value[1] <= high)
        _require(ok and (key != "light" or value[0] > 0), f"water.{key}", value,
                 f"[low, high] with {low} {'<' if key == 'light' else '<='} low <= high" + ("" if high is None else f" <= {high}"))
    for key in ("density_contrast", "density_drift", "read_std", "shot_std", "snow_spread"):
        _require(getattr(water, key) >= 0, f"water.{key}", getattr(water, key), "0 or more")
    _require(water.density_contrast < 1, "water.density_contrast", water.density_contrast, "below 1 (the density stays positive)")
    _require(water.max_gain >= 1, "water.max_gain", water.max_gain, "1 or more")
    _require(water.snow_particles >= 0, "water.snow_particles", water.snow_particles, "0 or more")


TIME_SYMMETRIC = ("off", "sequence", "window")


def check_eval(cfg: EvalConfig) -> None:
    """Every value of a ``duvio-eval`` config that can be checked without data."""
    _require(cfg.time_symmetric in TIME_SYMMETRIC, "time_symmetric", cfg.time_symmetric, " | ".join(TIME_SYMMETRIC))


def check_optim(lr: float, betas: list[float], prefix: str, weight_decay: float = 0.0) -> None:
    """Fails in one line naming the key when an optimiser value is out of range."""
    _require(lr > 0, f"{prefix}.lr", lr, "above 0")
    _require(len(betas) == 2 and all(0.0 <= b < 1.0 for b in betas), f"{prefix}.betas", list(betas), "two values in [0, 1)")
    _require(weight_decay >= 0, f"{prefix}.weight_decay", weight_decay, "0 or more")


def check_train(cfg: TrainConfig) -> None:
    """Every value of a ``duvio-train`` config that can be checked without data."""
    if not cfg.dehazer.checkpoint and (cfg.dehazer.keep_raw or cfg.require_dehazer):
        why = "dehazer.keep_raw stacks the raw frame beside the dehazed one" if cfg.dehazer.keep_raw else "this preset trains DU-VIO"
        raise ValueError(f"{why}: pass dehazer.checkpoint=FILE (a duvio-train-dehazer output)")
    _require(cfg.dehazer.start in ("trained", "identity"), "dehazer.start", cfg.dehazer.start, "trained or identity")
    if cfg.dehazer.start == "identity" and not cfg.dehazer.trainable:
        raise ValueError("dehazer.start=identity is the end-to-end arm's control: it needs dehazer.trainable=true")
    _require(cfg.dehazer.lr > 0, "dehazer.lr", cfg.dehazer.lr, "above 0")
    for key in ("fidelity_weight", "temporal_weight"):
        _require(getattr(cfg.dehazer, key) >= 0, f"dehazer.{key}", getattr(cfg.dehazer, key), "0 or more")
    check_data(cfg.data)
    check_optim(cfg.optim.lr, cfg.optim.betas, "optim", cfg.optim.weight_decay)
    _require(cfg.optim.alpha >= 0, "optim.alpha", cfg.optim.alpha, "0 or more")
    _require(0.0 <= cfg.optim.final_lr_ratio <= 1.0, "optim.final_lr_ratio", cfg.optim.final_lr_ratio, "in [0, 1]")
    _require(cfg.model.imu_window >= 2, "model.imu_window", cfg.model.imu_window, "2 or more (the IMU rate over the camera rate, plus one)")
    _require(0.0 <= cfg.model.modality_dropout <= 1.0, "model.modality_dropout", cfg.model.modality_dropout, "in [0, 1]")
    _require(cfg.model.fusion in ("concat", "soft"), "model.fusion", cfg.model.fusion, "concat or soft")
    sequence_validation = any("SequenceValidation" in str(c.get("_target_", "")) for c in cfg.callbacks.values() if c)
    monitors = ("val/loss", "val/ate_m", "val/trans_rmse_m") if sequence_validation else ("val/loss",)
    _require(cfg.monitor in monitors, "monitor", cfg.monitor, f"one of {monitors} (val/ate_m and val/trans_rmse_m need callbacks=trajectory)")


def check_train_dehazer(cfg: DehazeTrainConfig) -> None:
    """Every value of a ``duvio-train-dehazer`` config that can be checked without data."""
    check_data(cfg.data)
    check_optim(cfg.dehazer.lr, cfg.dehazer.betas, "dehazer")
    _require(0.0 < cfg.train_fraction < 1.0, "train_fraction", cfg.train_fraction, "in (0, 1)")
    _require(cfg.gap_frames >= 0, "gap_frames", cfg.gap_frames, "0 or more")
    _require(0.0 <= cfg.natural_share < 1.0, "natural_share", cfg.natural_share, "in [0, 1)")
    if cfg.severity_range is not None:
        bounds = list(cfg.severity_range)
        _require(len(bounds) == 2 and 0.0 <= bounds[0] <= bounds[1] <= 1.0, "severity_range", bounds, "[low, high] with 0 <= low <= high <= 1")
    for key in ("adversarial_weight", "l1_weight", "log_mse_weight", "perceptual_weight", "temporal_weight", "snow_weight", *POSE_TERMS):
        _require(getattr(cfg.dehazer, key) >= 0, f"dehazer.{key}", getattr(cfg.dehazer, key), "0 or more")
    _require(cfg.dehazer.snow_weight == 0 or cfg.dehazer.output in ("affine_snow", "flakes"), "dehazer.snow_weight",
             cfg.dehazer.snow_weight, f"0 with dehazer.output={cfg.dehazer.output} (the term holds the flake layer of outputs affine_snow and flakes)")
    _require(not cfg.dehazer.snow_noise or cfg.dehazer.snow_weight > 0, "dehazer.snow_noise", cfg.dehazer.snow_noise,
             "false while dehazer.snow_weight is 0 (it sets that term's target)")
    for key in POSE_TERMS:
        _require(getattr(cfg.dehazer, key) == 0 or bool(cfg.zero_shot.checkpoint), f"dehazer.{key}",
                 getattr(cfg.dehazer, key), "0 without zero_shot.checkpoint (the pose network the term trains for)")
    _require(not cfg.dehazer.pose_both_ways or any(getattr(cfg.dehazer, key) > 0 for key in POSE_TERMS), "dehazer.pose_both_ways",
             cfg.dehazer.pose_both_ways, f"false while {' and '.join(POSE_TERMS)} are 0 (it turns the pose terms' pairs round)")
    if cfg.zero_shot.severities is not None:
        severities = list(cfg.zero_shot.severities)
        _require(bool(severities) and all(0.0 <= s <= 1.0 for s in severities), "zero_shot.severities", severities,
                 "null (the run's severity) or a list of severities, each in [0, 1]")
    monitors = ("val/l1", *ZERO_SHOT_MONITORS) if cfg.zero_shot.checkpoint else ("val/l1",)
    _require(cfg.monitor in monitors, "monitor", cfg.monitor, f"one of {monitors} (the zero-shot ones need zero_shot.checkpoint)")


def check_eval_dehazer(cfg: DehazeEvalConfig) -> None:
    """Every value of a ``duvio-eval-dehazer`` config that can be checked without data."""
    _require(cfg.images in DEHAZER_TEST_IMAGES, "images", cfg.images, f"one of {list(DEHAZER_TEST_IMAGES)}")
    _require(cfg.test_every >= 1, "test_every", cfg.test_every, "1 or more")


def default_synthetic_root() -> Path:
    """:data:`SYNTHETIC_ROOT` resolved: ``$DUVIO_DATA_DIR/synthetic``, else ``data/synthetic`` in the launch folder."""
    return absolute(str(Path(os.environ.get("DUVIO_DATA_DIR", "data")) / "synthetic"))


def absolute(path: str) -> Path:
    """A config path resolved against the launch directory (Hydra may have changed the cwd)."""
    return Path(to_absolute_path(str(Path(path).expanduser())))


def compose_command(command: str, overrides: list[str] | tuple[str, ...] = ()) -> DictConfig:
    """The typed config a console command composes with these overrides, without running it.

    Args:
        command: the primary config, ``duvio-<command>`` with underscores (``train``, ``train_dehazer``, ``eval``, ...).
        overrides: Hydra overrides, as on the command line.
    """
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        return compose(config_name=command, overrides=list(overrides))


def register_configs() -> None:
    """Stores every schema under the name its YAML files extend."""
    store = ConfigStore.instance()
    store.store(name="synth_schema", node=SynthConfig)
    store.store(group="data", name="schema", node=DataConfig)
    store.store(group="scenario", name="schema", node=ScenarioConfig)
    store.store(group="scenario/water", name="schema", node=WaterConfig)
    store.store(group="model", name="schema", node=ModelConfig)
    store.store(group="trainer", name="schema", node=TrainerConfig)
    store.store(name="train_schema", node=TrainConfig)
    store.store(name="eval_schema", node=EvalConfig)
    store.store(name="train_dehazer_schema", node=DehazeTrainConfig)
    store.store(name="eval_dehazer_schema", node=DehazeEvalConfig)


register_configs()
