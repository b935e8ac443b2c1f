"""Gyro derotation: the homography against OpenCV and SciPy, a turning camera's frames brought together,
the camera the network keeps, and the errors."""

from dataclasses import replace

import cv2
import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from duvio.config import ModelConfig
from duvio.data.aqualoc import HARBOR_CALIBRATION
from duvio.geometry import make_pose
from duvio.models.derotation import (
    HARBOR_CAMERA,
    camera_matrix,
    derotate,
    euler_xyz_to_matrix,
    training_camera,
    warn_if_other_camera,
)
from duvio.models.vio import DUVIONet
from duvio.synth.render import FisheyeCamera, exposure_for_altitude, render_frame
from duvio.synth.seabed import make_seabed

SMALL = dict(encoder_channels=[4] * 9, visual_dim=8, inertial_channels=[4, 4, 4], inertial_dim=4, lstm_hidden=8, head_hidden=4)


def test_euler_angles_become_scipys_matrices():
    angles = torch.tensor(np.random.default_rng(0).uniform(-1.5, 1.5, (16, 3)))
    expected = Rotation.from_euler("xyz", angles.numpy()).as_matrix()
    assert np.allclose(euler_xyz_to_matrix(angles).numpy(), expected, atol=1e-12)


def test_the_camera_at_any_size_is_the_native_one_resized():
    native = camera_matrix(torch.tensor(HARBOR_CAMERA, dtype=torch.float64), HARBOR_CALIBRATION.resolution)
    assert np.allclose(native.numpy(), HARBOR_CALIBRATION.camera_matrix)
    fx, fy, cx, cy = HARBOR_CALIBRATION.intrinsics
    half = camera_matrix(torch.tensor(HARBOR_CAMERA, dtype=torch.float64), (320, 256)).numpy()
    assert np.allclose(half, [[fx / 2, 0, (cx + 0.5) / 2 - 0.5], [0, fy / 2, (cy + 0.5) / 2 - 0.5], [0, 0, 1]])


def test_derotation_is_opencvs_warp_by_the_rotation_homography():
    rng = np.random.default_rng(1)
    frame = cv2.GaussianBlur(rng.uniform(0, 1, (48, 64)).astype(np.float32), (0, 0), 2.0)
    angles = np.array([0.03, -0.02, 0.08])
    k = camera_matrix(torch.tensor(HARBOR_CAMERA, dtype=torch.float64), (64, 48)).numpy()
    homography = k @ Rotation.from_euler("xyz", angles).as_matrix() @ np.linalg.inv(k)
    expected = cv2.warpPerspective(frame, homography, (64, 48), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    warped = derotate(torch.from_numpy(frame)[None, None], torch.tensor(angles)[None], torch.tensor(HARBOR_CAMERA))
    assert np.abs(warped[0, 0].numpy() - expected)[4:-4, 4:-4].max() < 2e-3


def test_a_turning_cameras_frames_come_together_once_the_turn_is_taken_back():
    """Two renders of the seabed from one place, the second turned (mostly in yaw): derotated by the
    rotation between them, the second is close to the first (the fisheye is taken as a pinhole)."""
    camera, seabed = FisheyeCamera(HARBOR_CALIBRATION), make_seabed(np.random.default_rng(2), size=1024)
    down = make_pose(Rotation.from_euler("x", np.pi).as_matrix(), np.array([1.0, 1.0, 1.5]))
    turn = Rotation.from_euler("xyz", [0.01, -0.015, 0.09]).as_matrix()
    turned = down @ make_pose(turn, np.zeros(3))
    exposure = float(exposure_for_altitude(np.array(1.5))[()])
    first, second = (
        cv2.resize(render_frame(camera, seabed, pose, exposure, None), (128, 96), interpolation=cv2.INTER_AREA).astype(np.float32) / 255
        for pose in (down, turned)
    )
    angles = torch.tensor(Rotation.from_matrix(turn).as_euler("xyz"))[None]  # camera 2 -> camera 1
    back = derotate(torch.from_numpy(second)[None, None], angles, torch.tensor(HARBOR_CAMERA))[0, 0].numpy()
    inner = (slice(16, -16), slice(16, -16))
    raw, derotated = np.abs(first - second)[inner].mean(), np.abs(first - back)[inner].mean()
    assert derotated < 0.35 * raw


def test_the_training_split_has_one_camera_or_is_refused_naming_the_sequences():
    assert training_camera(["h01", "h07"], [HARBOR_CALIBRATION] * 2) == HARBOR_CAMERA
    other = replace(HARBOR_CALIBRATION, intrinsics=HARBOR_CALIBRATION.intrinsics * 1.1)
    with pytest.raises(ValueError, match="h01 has .* h07 has"):
        training_camera(["h01", "h07"], [HARBOR_CALIBRATION, other])


def test_a_derotating_network_needs_the_gyro_and_a_camera_and_without_turns_is_the_plain_network():
    torch.manual_seed(0)
    plain = DUVIONet(ModelConfig(**SMALL, gyro_prior=True), (64, 48)).eval()
    turning = DUVIONet(ModelConfig(**SMALL, gyro_prior=True, derotate=True), (64, 48)).eval()
    turning.load_state_dict({**plain.state_dict(), "camera": torch.zeros(4)})
    frames, imu, still = torch.rand(2, 4, 1, 48, 64), torch.randn(2, 3, 11, 6), torch.zeros(2, 3, 3)
    with pytest.raises(ValueError, match="no camera"):
        turning(frames, imu, gyro_rotation=still)
    turning.set_camera(HARBOR_CAMERA)
    assert "camera" in turning.state_dict()  # the checkpoint keeps it
    with torch.no_grad():
        assert torch.allclose(turning(frames, imu, gyro_rotation=still)[0], plain(frames, imu, gyro_rotation=still)[0], atol=1e-5)
        seen = []
        turning.visual.register_forward_pre_hook(lambda module, args: seen.append(args[0]))
        turned = torch.full((2, 3, 3), 0.05)
        turning(frames, imu, gyro_rotation=turned)
    pairs = seen[-1].view(2, 3, 2, 48, 64) + 0.5  # the encoder's input, offset taken back
    assert torch.allclose(pairs[:, :, 0], frames[:, :-1, 0], atol=1e-6)
    expected = derotate(frames[:, 1:].flatten(0, 1), turned.flatten(0, 1), torch.tensor(HARBOR_CAMERA)).view(2, 3, 48, 64)
    assert torch.allclose(pairs[:, :, 1], expected, atol=1e-6) and not torch.allclose(expected, frames[:, 1:, 0], atol=1e-2)
    no_prior = DUVIONet(ModelConfig(**SMALL, derotate=True), (64, 48))
    with pytest.raises(ValueError, match="model.derotate needs gyro_rotation"):
        no_prior(frames, imu)


def test_a_derotating_step_exports_to_onnx_and_agrees_with_pytorch(tmp_path):
    import onnxruntime

    from duvio.deploy import POSE_INPUTS, PoseStep, export_task, pose_example
    from duvio.tasks.pose import PoseTask

    torch.manual_seed(0)
    task = PoseTask(model={**SMALL, "gyro_prior": True, "derotate": True}, frames={"image_size": [64, 48], "cache_size": None})
    task.net.set_camera(HARBOR_CAMERA)
    (path,) = export_task(task, tmp_path, ("onnx",))
    frames, imu, _, h, c = pose_example(task)
    gyro = torch.tensor([[[0.02, -0.01, 0.06]]])
    with torch.no_grad():
        expected = PoseStep(task)(frames, imu, gyro, h, c)[0]
    feed = dict(zip(POSE_INPUTS, (frames.numpy(), imu.numpy(), gyro.numpy(), h.numpy(), c.numpy())))
    np.testing.assert_allclose(onnxruntime.InferenceSession(str(path)).run(None, feed)[0], expected.numpy(), atol=1e-5)


def test_a_sequence_of_another_camera_is_warned_about_by_name(caplog):
    net = DUVIONet(ModelConfig(**SMALL, gyro_prior=True, derotate=True), (64, 48))
    net.set_camera(HARBOR_CAMERA)
    with caplog.at_level("WARNING", logger="duvio.models.derotation"):
        warn_if_other_camera(net, "h01", HARBOR_CALIBRATION)
        warn_if_other_camera(DUVIONet(ModelConfig(**SMALL), (64, 48)), "mh_01", replace(HARBOR_CALIBRATION, resolution=(752, 480)))
        assert not caplog.records  # the same camera; a network that does not derotate
        warn_if_other_camera(net, "mh_01", replace(HARBOR_CALIBRATION, resolution=(752, 480)))
    (record,) = caplog.records
    assert record.getMessage().startswith("mh_01: its camera") and "training camera" in record.getMessage()


def test_the_warp_under_bf16_autocast_is_the_float32_one():
    """A bf16-mixed training must warp as the float32 evaluation does: in bf16 the pixel coordinates
    round to half a pixel and the frame comes out shifted."""
    frame = torch.from_numpy(cv2.GaussianBlur(np.random.default_rng(3).uniform(0, 1, (96, 128)).astype(np.float32), (0, 0), 2.0))
    frames, angles = frame[None, None].repeat(2, 1, 1, 1), torch.tensor([[0.0, 0.0, 0.0], [0.01, -0.02, 0.05]])
    expected = derotate(frames, angles, torch.tensor(HARBOR_CAMERA))
    with torch.autocast("cpu", dtype=torch.bfloat16):
        warped = derotate(frames, angles, torch.tensor(HARBOR_CAMERA))
    assert warped.dtype == torch.float32
    assert torch.equal(warped, expected)
    assert torch.allclose(expected[0], frames[0], atol=1e-5)  # no rotation: the frame itself
