"""The cable segmentation network: a small U-Net with a dilated bottleneck.

It sees the image at a scale where the cable is about :data:`NET_CABLE_WIDTH_PX` wide
(the segmenter resizes to that), so one set of weights serves any camera distance; it
predicts, per pixel, the logit of "cable is seen here". Three scales (1, 1/2, 1/4) and
dilations 2 and 4 at the coarsest give a receptive field of about 25 cable widths: enough
to tell a cable from a hole, a fixture's edge or a shadow, and cheap on a CPU.
"""

# torch is the optional `learned` extra: type-checked where it is installed, not an error where not.
# pyright: reportMissingImports=false

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
import torch
from torch import nn
from torch.nn import functional as F

IN_CHANNELS = 3


def _conv(c_in: int, c_out: int, dilation: int = 1) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(c_in, c_out, 3, padding=dilation, dilation=dilation, bias=False),
        nn.BatchNorm2d(c_out),
        nn.ReLU(inplace=True),
    )


class CableNet(nn.Module):
    """(B, 3, H, W) normalised image → (B, 1, H, W) cable logits; H and W multiples of 4."""

    def __init__(self, widths: Sequence[int] = (8, 16, 24)) -> None:
        super().__init__()
        c1, c2, c3 = (int(w) for w in widths)
        self.widths = (c1, c2, c3)
        self.enc1 = _conv(IN_CHANNELS, c1)
        self.enc2 = nn.Sequential(_conv(c1, c2), _conv(c2, c2))
        self.enc3 = nn.Sequential(_conv(c2, c3), _conv(c3, c3, 2), _conv(c3, c3, 4))
        self.lat3 = nn.Conv2d(c3, c2, 1)
        self.dec2 = _conv(c2, c2)
        self.lat2 = nn.Conv2d(c2, c1, 1)
        self.dec1 = _conv(c1, c1)
        self.head = nn.Conv2d(c1, 1, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        e1 = self.enc1(x)
        e2 = self.enc2(F.max_pool2d(e1, 2))
        e3 = self.enc3(F.max_pool2d(e2, 2))
        d2 = self.dec2(e2 + F.interpolate(self.lat3(e3), scale_factor=2.0, mode="nearest"))
        d1 = self.dec1(e1 + F.interpolate(self.lat2(d2), scale_factor=2.0, mode="nearest"))
        return self.head(d1)


def fold_batch_norm(net: CableNet) -> CableNet:
    """``net`` (in eval mode) with every batch norm folded into the convolution before it:
    the same function with a third fewer passes over the image (inference only)."""
    from torch.nn.utils.fusion import fuse_conv_bn_eval

    for m in net.modules():
        if isinstance(m, nn.Sequential) and len(m) == 3:
            conv, bn = m[0], m[1]
            if isinstance(conv, nn.Conv2d) and isinstance(bn, nn.BatchNorm2d):
                m[0] = fuse_conv_bn_eval(conv, bn)
                m[1] = nn.Identity()
    return net


def median_rgb(image_rgb: npt.NDArray[np.uint8]) -> npt.NDArray[np.float32]:
    """Each channel's median of an H×W×3 uint8 image, as :func:`normalise` takes it (the
    lower of the two middle values), from a histogram: a sort of the image's floats costs
    more than the network's first layer."""
    n = image_rgb.shape[0] * image_rgb.shape[1]
    out = np.empty(3, dtype=np.float32)
    for c in range(3):
        hist = np.bincount(image_rgb[:, :, c].ravel(), minlength=256)
        out[c] = float(np.searchsorted(np.cumsum(hist), (n - 1) // 2, side="right"))
    return out


def normalise(image_rgb: torch.Tensor) -> torch.Tensor:
    """(B, 3, H, W) uint8-range float → the network's input: each image less its median
    colour (the plate's, on a board photo), scaled; so the plate's colour and the overall
    exposure matter less than the cable's contrast with it."""
    b = image_rgb.shape[0]
    med = image_rgb.reshape(b, 3, -1).median(dim=2).values[:, :, None, None]
    return (image_rgb - med) / 64.0
