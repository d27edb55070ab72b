"""The MvCHM aggregation network (torch): PointNet over pillars, a BEV backbone and a heatmap head.

Layout as in the authors' code (notes/mvchm-reference.md): PointNet Linear(D -> C, no bias) +
BN + ReLU, max over each pillar's points, scattered to a BEV image; three backbone blocks of
3, 5, 5 3x3 convs (the first of each with stride 2) with ``blocks`` channels; each block's
output upsampled back to the pillar resolution (x2, x4, x8) to ``up`` channels and concatenated;
head: 3x3 conv + ReLU, dilated 3x3 (d = 2) + BN + ReLU, dilated 3x3 (d = 4) -> one logit per
pillar. The BEV is zero-padded to a multiple of 8 and cropped back, so any grid works: the
network is fully convolutional, and ``forward(..., shape=)`` runs it on a pillar grid other than
the one it was built with (a collection's sequences each have their own); only the optional
coverage channels are one grid's.
"""
from __future__ import annotations

import math
import warnings

import torch
from torch import nn

# index_reduce is marked beta in torch 2.x; its semantics (amax with include_self) are what we need
warnings.filterwarnings("ignore", message=r"index_reduce\(\) is in beta")


class PillarNet(nn.Module):
    """PointNet over pillars: Linear(D, C, no bias) + BN + ReLU, max per pillar, BEV scatter."""

    def __init__(self, in_dim: int, channels: int, shape: tuple[int, int]):
        super().__init__()
        self.linear = nn.Linear(in_dim, channels, bias=False)
        self.norm = nn.BatchNorm1d(channels, eps=1e-3, momentum=0.1)
        self.channels = channels
        self.shape = (int(shape[0]), int(shape[1]))

    def forward(self, features: torch.Tensor, index: torch.Tensor, batch_size: int, shape=None) -> torch.Tensor:
        """``features`` (M, D); ``index`` (M,) = b * nx * ny + gx * ny + gy -> (B, C, nx, ny);
        ``shape`` (nx, ny): the batch's pillar grid (default: the one built with)."""
        nx, ny = self.shape if shape is None else (int(shape[0]), int(shape[1]))
        x = self.linear(features)
        if x.shape[0] > 1 or not self.training:
            x = self.norm(x)
        x = torch.relu(x)
        bev = x.new_zeros(batch_size * nx * ny, self.channels)
        if len(index):
            # after ReLU every value is >= 0, so the zero background is neutral for the max
            bev = bev.index_reduce(0, index, x, "amax", include_self=True)
        return bev.view(batch_size, nx, ny, self.channels).permute(0, 3, 1, 2).contiguous()


def _conv(cin, cout, stride=1, dilation=1, bn=True, relu=True):
    layers = [nn.Conv2d(cin, cout, 3, stride=stride, padding=dilation, dilation=dilation, bias=not bn)]
    if bn:
        layers.append(nn.BatchNorm2d(cout, eps=1e-3, momentum=0.1))
    if relu:
        layers.append(nn.ReLU(inplace=True))
    return layers


class MvCHMNet(nn.Module):
    """Pillar features -> BEV logits (B, nx, ny)."""

    def __init__(self, in_dim: int, shape: tuple[int, int], pfn: int = 64,
                 blocks=(64, 128, 256), layers=(3, 5, 5), up: int = 128, head: int = 128,
                 coverage=None):
        super().__init__()
        self.shape = (int(shape[0]), int(shape[1]))
        # optional static BEV channels (an mvbench extension, off in the paper's config): the
        # fraction of cameras that see each cell, so that the network can tell a two-view person
        # in a two-camera corner from a two-board ghost where five cameras look
        if coverage is not None:
            self.register_buffer("coverage", torch.as_tensor(coverage, dtype=torch.float32)[None])
        else:
            self.coverage = None
        self.pfn = PillarNet(in_dim, pfn, self.shape)
        self.blocks = nn.ModuleList()
        self.ups = nn.ModuleList()
        cin = pfn + (0 if coverage is None else int(len(coverage)))
        for i, (c, n) in enumerate(zip(blocks, layers)):
            mods = _conv(cin, c, stride=2)
            for _ in range(n - 1):
                mods += _conv(c, c)
            self.blocks.append(nn.Sequential(*mods))
            s = 2 ** (i + 1)
            self.ups.append(nn.Sequential(nn.ConvTranspose2d(c, up, s, stride=s, bias=False),
                                          nn.BatchNorm2d(up, eps=1e-3, momentum=0.1), nn.ReLU(inplace=True)))
            cin = c
        self.head = nn.Sequential(*_conv(up * len(blocks), head, bn=False), *_conv(head, head, dilation=2),
                                  *_conv(head, 1, dilation=4, bn=False, relu=False))
        # CenterNet's prior: start at sigmoid = 0.1 everywhere so the focal loss is stable
        nn.init.constant_(self.head[-1].bias, -math.log((1 - 0.1) / 0.1))
        self.stride = 2 ** len(blocks)

    def forward(self, features, index, batch_size: int, shape=None) -> torch.Tensor:
        """Logits (B, nx, ny) on the pillar grid ``shape`` (default: the one built with)."""
        nx, ny = self.shape if shape is None else (int(shape[0]), int(shape[1]))
        x = self.pfn(features, index, batch_size, (nx, ny))
        if self.coverage is not None:
            if (nx, ny) != self.shape:
                raise ValueError(f"coverage channels are on a {self.shape} grid, not {(nx, ny)}")
            x = torch.cat([x, self.coverage.expand(batch_size, -1, -1, -1)], dim=1)
        px, py = (-nx) % self.stride, (-ny) % self.stride
        if px or py:
            x = nn.functional.pad(x, (0, py, 0, px))
        outs = []
        for block, up in zip(self.blocks, self.ups):
            x = block(x)
            outs.append(up(x))
        y = self.head(torch.cat(outs, dim=1))
        return y[:, 0, :nx, :ny]


def build_model(config: dict, in_dim: int, shape, coverage=None) -> MvCHMNet:
    """The network of a training config (see :data:`mvbench.baseline.train.CONFIGS`);
    ``coverage`` (E, nx, ny) static channels when ``config['coverage']`` is on."""
    return MvCHMNet(in_dim, shape, pfn=config["pfn"], blocks=tuple(config["blocks"]),
                    layers=tuple(config["layers"]), up=config["up"], head=config["head"],
                    coverage=coverage if config.get("coverage") else None)


def select_device(device: str | None = None, threads: int | None = None, distributed: bool = False) -> torch.device:
    """The torch device to run on (default: cuda when available, else cpu), checked; sets the
    CPU thread count; under torchrun (``distributed``) joins the process group (NCCL on GPUs,
    gloo on CPUs) and takes this process's GPU."""
    from mvbench.errors import UsageError
    if threads:
        torch.set_num_threads(int(threads))
    try:
        dev = torch.device(device or ("cuda" if torch.cuda.is_available() else "cpu"))
    except (RuntimeError, TypeError, ValueError):
        raise UsageError(f"unknown torch device {device!r}", hint="use cpu, cuda or cuda:N") from None
    if dev.type == "cuda" and not torch.cuda.is_available():
        raise UsageError(f"device {device!r}: CUDA is not available here", hint="use --device cpu")
    if dev.type == "mps" and not torch.backends.mps.is_available():
        raise UsageError(f"device {device!r}: MPS is not available here", hint="use --device cpu")
    if dev.type not in ("cpu", "cuda", "mps"):
        raise UsageError(f"device {device!r} is not supported", hint="use cpu, cuda, cuda:N or mps")
    if dev.type == "cuda" and dev.index is not None and dev.index >= torch.cuda.device_count():
        raise UsageError(f"device {device!r}: only {torch.cuda.device_count()} CUDA devices here")
    if distributed:
        import os

        import torch.distributed as dist
        dist.init_process_group("nccl" if dev.type == "cuda" else "gloo")
        if dev.type == "cuda":
            dev = torch.device("cuda", int(os.environ.get("LOCAL_RANK", "0")))
            torch.cuda.set_device(dev)
    return dev
