"""Image quality on the 0-255 scale: what the dehazer's validation and its evaluation report."""

from __future__ import annotations

from torch import Tensor
from torchmetrics import MeanSquaredError, MetricCollection
from torchmetrics.image import PeakSignalNoiseRatio, StructuralSimilarityIndexMeasure

PIXEL_RANGE = 255.0
"""Metrics are computed on the 0-255 scale (as the paper's MSE of 150-260 implies)."""


def image_metrics() -> MetricCollection:
    """PSNR, SSIM, MSE and RMSE of images on the 0-255 scale.

    ``psnr`` and ``ssim`` are means over the images, as dehazing papers (and the paper's Table II)
    report them; ``psnr_pooled`` is the PSNR of the mean squared error over all images' pixels.
    """
    return MetricCollection(
        {
            "psnr": PeakSignalNoiseRatio(data_range=PIXEL_RANGE, dim=(1, 2, 3)),
            "psnr_pooled": PeakSignalNoiseRatio(data_range=PIXEL_RANGE),
            "ssim": StructuralSimilarityIndexMeasure(data_range=PIXEL_RANGE),
            "mse": MeanSquaredError(),
            "rmse": MeanSquaredError(squared=False),
        }
    )


def change_correlation(first: Tensor, second: Tensor, clean_first: Tensor, clean_second: Tensor) -> Tensor:
    """How well a frame pair keeps the clean pair's change, whatever its gain and offset.

    The Pearson correlation, over each pair's pixels, of ``second - first`` with
    ``clean_second - clean_first``: 1 when the restored change is the clean change up to a gain
    and an offset, 0 when it is unrelated (noise, or a veil that moves). What frame-to-frame
    odometry needs from the frames, unlike PSNR, which a gain error or a mean shift lowers.

    Shape:
        four (N, C, H, W) tensors -> (N,).
    """
    change = (second - first).flatten(1).double()
    truth = (clean_second - clean_first).flatten(1).double()
    change = change - change.mean(dim=1, keepdim=True)
    truth = truth - truth.mean(dim=1, keepdim=True)
    scale = (change.norm(dim=1) * truth.norm(dim=1)).clamp(min=1e-12)
    return ((change * truth).sum(dim=1) / scale).to(first.dtype)
