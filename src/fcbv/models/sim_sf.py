"""Sim-SF: the paper's 2D image-based baseline (after SpeedFolding), visual features learned
with the policy.

- :class:`ResNeXtEncoder`: torchvision's ``resnext50_32x4d(weights=None)`` (random init: no
  weights are downloaded) with its stem taking the 4-channel RGB-D image, returning the input and
  each stage's output as U-Net skips (strides 1, 2, 4, 8, 16, 32).
- :class:`UNetDecoder`: up-blocks (:class:`UpBlock`: upsample, concatenate the skip,
  conv-BN-ReLU twice) from the bottleneck back to the full image.
- :class:`PixelHead`: per pixel a Q logit and an ``M_e = 8`` embedding, one per head (Fling, Pick,
  Place, Drag), as FCBV-Net's per-point heads.
- :class:`SimSF`: the LightningModule. The primitive head (global max pool of the bottleneck),
  the descriptors ``d = [Q || u_norm || v_norm || e]``, NN_Q and every loss term are FCBV-Net's
  (:class:`~fcbv.models.fcbv_net.BimanualValueTask`); the Q maps already lie on the 192 x 192
  plane, so the heatmap loss reads them directly on the garment mask's pixels (where FCBV-Net's
  points land), off-garment targets reaching the nearest garment pixels as FCBV-Net's do.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path

import torch
from torch import Tensor, nn
from torch.nn import functional as F

from fcbv.vocabulary import HEADS
from fcbv.models.fcbv_net import BimanualValueTask, PairValueHead, PrimitiveHead, descriptors
from fcbv.models.features import read_lightning_checkpoint

#: RGB + normalised depth.
IMAGE_CHANNELS = 4


@dataclass
class SimSFConfig:
    """Network sizes. Paper numbers: ResNeXt-50 encoder, U-Net decoders, M_e = 8, 192x192."""

    # our choice: up-block widths from the bottleneck (1/32) to the full image, one per skip
    decoder_widths: list[int] = field(default_factory=lambda: [512, 256, 128, 64, 32])
    separate_decoders: bool = True  # paper: "U-Net decoders", one per head; False: one shared (CPU scale)
    head_mlp: list[int] = field(default_factory=lambda: [32])  # per-head 1x1-conv widths; our choice
    embedding_dim: int = 8  # paper: M_e = 8
    primitive_mlp: list[int] = field(default_factory=lambda: [512, 256])  # our choice
    pair_mlp: list[int] = field(default_factory=lambda: [64, 64])  # NN_Q hidden widths; our choice
    image_size: int = 192  # paper: 192x192 plane; a multiple of the encoder's stride 32
    rgb_mean: float = 0.5  # rgb_norm = (rgb - mean) / std; our choice, as FCBV-Net's
    rgb_std: float = 0.5
    table_depth: float = 2.0  # metres from the camera to the table (configs/sim: camera height 2.0)
    depth_scale: float = 0.1  # our choice: metres of height above the table that normalise to 1

    @property
    def descriptor_dim(self) -> int:
        return 1 + 2 + self.embedding_dim

    def __post_init__(self) -> None:
        if self.image_size % ResNeXtEncoder.stride:
            raise ValueError(f"image_size must be a multiple of the encoder's stride {ResNeXtEncoder.stride}, got {self.image_size}")
        if len(self.decoder_widths) != ResNeXtEncoder.levels:
            raise ValueError(f"decoder_widths needs one width per up-block ({ResNeXtEncoder.levels}), got {self.decoder_widths}")


def conv_bn_relu(in_channels: int, out_channels: int, kernel_size: int = 3) -> list[nn.Module]:
    """A same-size convolution, batch norm and ReLU."""
    return [nn.Conv2d(in_channels, out_channels, kernel_size, padding=kernel_size // 2, bias=False),
            nn.BatchNorm2d(out_channels), nn.ReLU(inplace=True)]


class ResNeXtEncoder(nn.Module):
    """torchvision ``resnext50_32x4d`` (random init) on ``in_channels``-channel images.

    The stem convolution is rebuilt for ``in_channels`` (same kernel, stride and padding,
    torchvision's Kaiming init); the classifier is dropped.

    Shapes:
        ``(B, C_in, S, S)`` -> ``[x (B, C_in, S, S), stem (B, 64, S/2, S/2), layer1 (B, 256, S/4,
        S/4), layer2 (B, 512, S/8, S/8), layer3 (B, 1024, S/16, S/16), layer4 (B, 2048, S/32,
        S/32)]``.
    """

    #: Total downsampling, and the number of up-blocks that return to full resolution.
    stride = 32
    levels = 5

    def __init__(self, in_channels: int = IMAGE_CHANNELS) -> None:
        super().__init__()
        from torchvision.models import resnext50_32x4d

        net = resnext50_32x4d(weights=None)
        old = net.conv1
        stem = nn.Conv2d(in_channels, old.out_channels, old.kernel_size, old.stride, old.padding, bias=False)
        nn.init.kaiming_normal_(stem.weight, mode="fan_out", nonlinearity="relu")  # as torchvision inits conv1
        self.stem = nn.Sequential(stem, net.bn1, net.relu)
        self.pool = net.maxpool
        self.stages = nn.ModuleList([net.layer1, net.layer2, net.layer3, net.layer4])
        #: Channels of the returned levels, input first.
        self.channels = [in_channels, old.out_channels] + [stage[-1].conv3.out_channels for stage in self.stages]

    def forward(self, x: Tensor) -> list[Tensor]:
        levels = [x, self.stem(x)]
        y = self.pool(levels[-1])
        for stage in self.stages:
            y = stage(y)
            levels.append(y)
        return levels


class UpBlock(nn.Module):
    """Upsample to the skip's size (bilinear), concatenate the skip, two conv-BN-ReLU.

    Shapes:
        ``x (B, C_in, h, w)``, ``skip (B, C_skip, H, W)`` -> ``(B, C_out, H, W)``.
    """

    def __init__(self, in_channels: int, skip_channels: int, out_channels: int) -> None:
        super().__init__()
        self.convs = nn.Sequential(*conv_bn_relu(in_channels + skip_channels, out_channels), *conv_bn_relu(out_channels, out_channels))

    def forward(self, x: Tensor, skip: Tensor) -> Tensor:
        x = F.interpolate(x, size=skip.shape[-2:], mode="bilinear", align_corners=False)
        return self.convs(torch.cat([x, skip], dim=1))


class UNetDecoder(nn.Module):
    """Up-blocks from the deepest encoder level to the full image, each taking the next
    shallower level as its skip.

    Args:
        channels: The encoder levels' channels, input first (:attr:`ResNeXtEncoder.channels`).
        widths: Each up-block's output width, deepest first (``len(channels) - 1`` of them).

    Shapes:
        the encoder's levels -> ``(B, widths[-1], S, S)``.
    """

    def __init__(self, channels: list[int], widths: list[int]) -> None:
        super().__init__()
        if len(widths) != len(channels) - 1:
            raise ValueError(f"{len(channels)} encoder levels need {len(channels) - 1} decoder widths, got {widths}")
        inputs = [channels[-1], *widths[:-1]]
        skips = channels[-2::-1]  # the next shallower level of each block
        self.blocks = nn.ModuleList(UpBlock(i, s, o) for i, s, o in zip(inputs, skips, widths))

    def forward(self, levels: list[Tensor]) -> Tensor:
        x = levels[-1]
        for block, skip in zip(self.blocks, levels[-2::-1]):
            x = block(x, skip)
        return x


class PixelHead(nn.Module):
    """Per pixel a Q logit and an embedding: 1x1 conv-BN-ReLU layers, then a 1x1 convolution.

    Shapes:
        ``(B, C, S, S)`` -> ``q (B, S, S)``, ``embedding (B, M_e, S, S)``.
    """

    def __init__(self, in_channels: int, hidden: list[int], embedding_dim: int) -> None:
        super().__init__()
        widths = [in_channels, *hidden]
        layers = [m for a, b in zip(widths[:-1], widths[1:]) for m in conv_bn_relu(a, b, kernel_size=1)]
        self.mlp = nn.Sequential(*layers, nn.Conv2d(widths[-1], 1 + embedding_dim, 1))

    def forward(self, x: Tensor) -> tuple[Tensor, Tensor]:
        out = self.mlp(x)
        return out[:, 0], out[:, 1:]


def pixel_centres(size: int, device: torch.device | str | None = None) -> Tensor:
    """Continuous ``(u, v)`` of every pixel centre in row-major order (flat index ``v * S + u``,
    as :func:`~fcbv.models.ops.project_to_image` lays out the plane): ``(S * S, 2)``."""
    coords = torch.arange(size, dtype=torch.float32, device=device) + 0.5
    v, u = torch.meshgrid(coords, coords, indexing="ij")
    return torch.stack([u.reshape(-1), v.reshape(-1)], dim=-1)


class SimSF(BimanualValueTask):
    """Sim-SF with FCBV-Net's loss, trained on ``GarmentDataModule(mode="transitions")`` from
    the items' ``rgb``, ``depth`` and ``mask`` images.

    The input is ``[rgb_norm || depth_norm]`` with ``depth_norm = mask * (table_depth - depth) /
    depth_scale``, the garment's height above the table (0 off the garment and outside the image
    after augmentation).

    Args:
        net: Network sizes (:class:`SimSFConfig`).
        loss_settings: FCBV-Net's loss and optimiser settings
            (:class:`~fcbv.models.fcbv_net.BimanualValueTask`).
    """

    hparams_ignore = ("net",)

    def __init__(
        self,
        net: SimSFConfig = SimSFConfig(),
        **loss_settings,
    ) -> None:
        super().__init__(**loss_settings)
        self.hparams["net"] = asdict(net)  # plain data only, so that checkpoints load with weights_only
        self.net_config = net
        self.encoder = ResNeXtEncoder(IMAGE_CHANNELS)
        decoders = len(HEADS) if net.separate_decoders else 1
        self.decoders = nn.ModuleList(UNetDecoder(self.encoder.channels, net.decoder_widths) for _ in range(decoders))
        self.heads = nn.ModuleList(PixelHead(net.decoder_widths[-1], net.head_mlp, net.embedding_dim) for _ in HEADS)
        self.primitive_head = PrimitiveHead(self.encoder.channels[-1], net.primitive_mlp, pos_channels=0)
        self.pair_head = PairValueHead(net.descriptor_dim, net.pair_mlp)
        self.register_buffer("pixels", pixel_centres(net.image_size), persistent=False)
        self.check_coverage_head()  # no coverage head: lambda_coverage must stay 0

    # ------------------------------------------------------------------ inference
    def image_input(self, rgb: Tensor, depth: Tensor, mask: Tensor) -> Tensor:
        """The network input ``(B, 4, S, S)`` from ``rgb (B, 3, S, S)`` in [0, 1], ``depth (B, 1,
        S, S)`` metres along the optical axis and the garment ``mask (B, 1, S, S)``."""
        size = self.net_config.image_size
        expected = {"rgb": (3, size, size), "depth": (1, size, size), "mask": (1, size, size)}
        for name, value in (("rgb", rgb), ("depth", depth), ("mask", mask)):
            if value.ndim != 4 or tuple(value.shape[1:]) != expected[name] or len(value) != len(rgb):
                raise ValueError(f"SimSF takes rgb (B, 3, {size}, {size}), depth and mask (B, 1, {size}, {size}) "
                                 f"(net.image_size = {size}); got {name} {tuple(value.shape)}")
        cfg = self.net_config
        height = (cfg.table_depth - depth) / cfg.depth_scale * (mask > 0.5)
        return torch.cat([(rgb - cfg.rgb_mean) / cfg.rgb_std, height.to(rgb)], dim=1)

    def forward(self, rgb: Tensor, depth: Tensor, mask: Tensor) -> dict[str, Tensor]:
        """``rgb (B, 3, S, S)`` in [0, 1], ``depth (B, 1, S, S)`` metres, ``mask (B, 1, S, S)``
        -> ``logits (B, 4)``, per pixel (``N = S * S``, row-major, pixels at
        :func:`pixel_centres`) ``q (B, 4, N)``, ``embedding (B, 4, N, M_e)`` and ``descriptors
        (B, 4, N, 11)``; heads in :data:`~fcbv.data.datamodule.HEADS` order."""
        levels = self.encoder(self.image_input(rgb, depth, mask))
        decoded = [decoder(levels) for decoder in self.decoders]
        q, embedding = zip(*(head(decoded[k if len(decoded) > 1 else 0]) for k, head in enumerate(self.heads)))
        batch = len(rgb)
        q = torch.stack(q, dim=1).flatten(2)  # (B, 4, N)
        embedding = torch.stack(embedding, dim=1).flatten(3).transpose(2, 3)  # (B, 4, N, M_e)
        bottleneck = levels[-1].flatten(2).transpose(1, 2)  # (B, h * w, 2048)
        return {
            "logits": self.primitive_head(bottleneck),
            "q": q,
            "embedding": embedding,
            "descriptors": descriptors(q, embedding, self.pixels.expand(batch, -1, -1), self.net_config.image_size),
        }

    # ------------------------------------------------------------------ loss hooks
    def forward_batch(self, batch: dict[str, Tensor]) -> dict[str, Tensor]:
        return self(batch["rgb"], batch["depth"], batch["mask"])

    def heatmap_images(self, batch: dict[str, Tensor], out: dict[str, Tensor]) -> tuple[Tensor, Tensor]:
        """The Q maps as they are, ``(B, 4, S, S)``, and the garment mask's pixels (where
        FCBV-Net's points land). The loss reads the maps on the garment only, as FCBV-Net's: the
        policy picks garment pixels alone, so a target on bare table is learnt on the garment
        pixels next to it (``heatmap_average="cell_max"``), not on table pixels it would never
        choose."""
        size = self.net_config.image_size
        if batch["heatmaps"].shape[-1] != size:
            raise ValueError(f"heatmaps are {batch['heatmaps'].shape[-1]}x{batch['heatmaps'].shape[-1]} but SimSF's plane is {size}x{size}")
        image = out["q"].reshape(len(out["q"]), len(HEADS), size, size)
        covered = (batch["mask"] > 0.5).expand_as(image)
        return image, covered

    def pair_locations(self, batch: dict[str, Tensor], out: dict[str, Tensor]) -> tuple[Tensor, Tensor]:
        """Every pixel centre; random pairs only on the garment."""
        return self.pixels.expand(len(batch["mask"]), -1, -1), batch["mask"].flatten(1) > 0.5

    @classmethod
    def load_checkpoint(cls, path: str | Path, map_location: str | torch.device = "cpu") -> "SimSF":
        """A trained SimSF from a Lightning checkpoint, read with ``weights_only`` (no code runs
        on load) and in eval mode; errors name the file."""
        hparams, state = read_lightning_checkpoint(path, "SimSF", map_location)
        if not isinstance(hparams.get("net"), dict) or "decoder_widths" not in hparams["net"]:
            raise ValueError(f"{path}: not a SimSF checkpoint (its hyper-parameters lack net.decoder_widths)")
        hparams["net"] = SimSFConfig(**hparams["net"])
        model = cls(**hparams)
        model.load_state_dict(state)
        return model.eval()
