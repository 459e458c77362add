"""Tiny TorchScript detectors built in the tests: hand-weighted ones whose outputs are known
exactly, and randomly initialised ones (seeded) that exercise the decoding on arbitrary output.
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import torch
from torch import Tensor, nn

CUP, CHAIR = 41, 56  # indices in the 80 COCO classes
BOX_W, BOX_H = 16.0, 8.0  # input pixels


class CentredYolo(nn.Module):
    """Three candidates centred on the network input, 16 x 8 input pixels: a cup scoring the
    input's mean, the same cup shifted one pixel at half the score (class-wise NMS removes it),
    and a chair there scoring 0.9 (kept: another class). YOLOv8 layout, (1, 4 + C, 3); with
    ``objectness`` YOLOv5's (1, 3, 5 + C), objectness 0.8 and class scores divided by it, plus
    a second output as YOLOv5 exports have."""

    def __init__(self, num_classes: int = 80, cup: int = CUP, chair: int = CHAIR,
                 objectness: bool = False) -> None:
        super().__init__()
        self.num_classes = num_classes
        self.cup = cup
        self.chair = chair
        self.objectness = objectness

    def forward(self, x: Tensor) -> tuple[Tensor, list[Tensor]]:
        height = float(x.shape[2])
        width = float(x.shape[3])
        mean = x.mean()
        first = 5 if self.objectness else 4
        out = torch.zeros(3, first + self.num_classes)
        box = torch.tensor([width / 2.0, height / 2.0, 16.0, 8.0])  # BOX_W, BOX_H
        shifted = box + torch.tensor([1.0, 0.0, 0.0, 0.0])
        out[0, :4] = box
        out[1, :4] = shifted
        out[2, :4] = shifted
        scale = 1.0
        if self.objectness:
            out[:, 4] = 0.8
            scale = 0.8
        out[0, first + self.cup] = mean / scale
        out[1, first + self.cup] = mean * 0.5 / scale
        out[2, first + self.chair] = 0.9 / scale
        if self.objectness:
            return out.unsqueeze(0), [out]
        return out.t().unsqueeze(0), [out]


class Weak(nn.Module):
    """YOLOv5 layout: a candidate whose class score 0.9 is cut by objectness 0.2 to 0.18."""

    def __init__(self) -> None:
        super().__init__()
        self.cup = CUP
        self.chair = CHAIR

    def forward(self, x: Tensor) -> Tensor:
        out = torch.zeros(1, 2, 85)
        out[0, :, :4] = torch.tensor([float(x.shape[3]) / 2.0, float(x.shape[2]) / 2.0, 8.0, 8.0])
        out[0, 0, 4] = 0.2
        out[0, 0, 5 + self.cup] = 0.9
        out[0, 1, 4] = 0.9
        out[0, 1, 5 + self.chair] = 0.5
        return out


class TinyYolo(nn.Module):
    """Two random convolutions to YOLOv8's layout: (1, 84, H/4 * W/4) with centres anywhere in
    the input, sizes up to half of it, sigmoid class scores."""

    def __init__(self) -> None:
        super().__init__()
        self.features = nn.Conv2d(3, 8, 3, stride=2, padding=1)
        self.head = nn.Conv2d(8, 84, 3, stride=2, padding=1)

    def forward(self, x: Tensor) -> Tensor:
        p = self.head(torch.relu(self.features(x))).flatten(2)
        size = torch.tensor([float(x.shape[3]), float(x.shape[2])]).view(1, 2, 1)
        centres = torch.sigmoid(p[:, :2]) * size
        sizes = torch.sigmoid(p[:, 2:4]) * size / 2.0
        return torch.cat([centres, sizes, torch.sigmoid(p[:, 4:] * 4.0)], dim=1)


class BadShape(nn.Module):
    def forward(self, x: Tensor) -> Tensor:
        return torch.zeros(1, 10, 7) + x.mean()


class NeedsOneChannel(nn.Module):
    def __init__(self) -> None:
        super().__init__()
        self.conv = nn.Conv2d(1, 84, 1)

    def forward(self, x: Tensor) -> Tensor:
        return self.conv(x).flatten(2)


class TinyMaskRCNN(nn.Module):
    """torchvision's scripted output format, (losses, detections), with four fixed boxes: a cup
    scoring the image's mean (COCO id 47), a chair 0.9 (62), an unused id 12 at 0.99 and a tv
    0.3 (72). The cup's mask is 0.8 on 8 x 12 pixels and 0.4 around them; the chair's mask is
    a random convolution of the image (seeded), sigmoid."""

    def __init__(self) -> None:
        super().__init__()
        self.mask_head = nn.Conv2d(3, 1, 3, padding=1)

    def forward(self, images: list[Tensor]) -> tuple[dict[str, Tensor], list[dict[str, Tensor]]]:
        image = images[0]
        height = image.shape[1]
        width = image.shape[2]
        boxes = torch.tensor([[4.0, 6.0, 20.0, 18.0], [30.0, 10.0, 50.0, 30.0],
                              [0.0, 0.0, 10.0, 10.0], [10.0, 20.0, 60.0, 40.0]])
        labels = torch.tensor([47, 62, 12, 72])
        scores = torch.stack([image.mean(), torch.tensor(0.9), torch.tensor(0.99),
                              torch.tensor(0.3)])
        masks = torch.zeros(4, 1, height, width)
        masks[0, 0, 6:18, 4:20] = 0.4
        masks[0, 0, 8:16, 6:18] = 0.8
        masks[1, 0] = torch.sigmoid(self.mask_head(image.unsqueeze(0))[0, 0])
        losses: dict[str, Tensor] = {}
        return losses, [{"boxes": boxes, "labels": labels, "scores": scores, "masks": masks}]


def script(module: nn.Module) -> torch.jit.ScriptModule:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # TorchScript: what exports are
        return torch.jit.script(module.eval())


def save(module: nn.Module, path: Path, metadata: dict[str, object] | str | None = None) -> Path:
    """``module`` scripted and saved, with ``metadata`` as its config.txt (JSON unless text)."""
    extra = {} if metadata is None else {
        "config.txt": metadata if isinstance(metadata, str) else json.dumps(metadata)}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        torch.jit.save(script(module), str(path), _extra_files=extra)
    return path


def seeded(factory: type[nn.Module]) -> nn.Module:
    torch.manual_seed(0)
    return factory()
