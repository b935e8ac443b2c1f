"""Image quality on the 0-255 scale: what the dehazer's validation and its evaluation report."""

from __future__ import annotations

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
