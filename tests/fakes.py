"""Small fakes the tests share: tiny network configs, fake transitions and batches, a trained
tiny checkpoint, the fast demo flags, pairs of a deformed sheet for the F_feat pre-trainer (as a
Dataset and a DataModule), and callbacks for ``fcbv fit`` resume tests. The fixtures built on
them (``features_file``, ``framed_features_file``) are in conftest.py."""

from __future__ import annotations

from pathlib import Path

import lightning as L
import numpy as np
import torch
from torch.utils.data import Dataset

from conftest import coarse_sim_config
from fcbv.config import REPO_ROOT
from fcbv.data.collect import CollectConfig
from fcbv.data.datamodule import HEADS
from fcbv.models.fcbv_net import FCBVConfig, FCBVNet
from fcbv.models.pointnet2 import PointNet2Config
from fcbv.models.sim_sf import SimSFConfig
from fcbv.sim.camera import Camera, CameraConfig

SIZE = 32  # FCBV-Net's heatmap side in the fake batches
SIM_SF_SIZE = 64  # Sim-SF's image side (a multiple of the encoder's stride 32)
TRANSITION_IMAGE = 192  # the camera's image side in camera-consistent fake transitions
DEMO_YAML = REPO_ROOT / "configs" / "sim" / "demo.yaml"

#: Small and fast: the demo's coarse garment, a 64 px camera, a short crumple and settle.
FAST = [
    "--config", str(DEMO_YAML),
    "--sim.camera.image_size", "64",
    "--sim.camera.num_points", "300",
    "--sim.crumple.drops", "[1, 1]",
    "--sim.crumple.twist_probability", "0.0",
    "--sim.primitives.settle_time", "0.3",
]


def tiny_network(in_channels: int = 3, out: int = 16) -> PointNet2Config:
    return PointNet2Config(
        in_channels=in_channels,
        set_abstractions=[dict(samples=32, radius=0.3, neighbours=8, mlp=[16, 16]), dict(samples=8, radius=0.6, neighbours=8, mlp=[16, 32])],
        global_mlp=[32, 32],
        propagations=[dict(k=1, mlp=[32]), dict(k=3, mlp=[32]), dict(k=3, mlp=[16])],
        head=[16, out],
    )


def turn_about_z(points: torch.Tensor, angle: float) -> torch.Tensor:
    c, s = np.cos(angle), np.sin(angle)
    return points @ torch.tensor([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]], dtype=points.dtype).T


def fake_transitions(count: int, episode0: int = 0, n: int = 16, size: int = 8) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(episode0)
    return {
        "points": rng.normal(size=(count, n, 3)).astype(np.float32),
        "colors": rng.integers(0, 256, (count, n, 3)).astype(np.uint8),
        "pixels": rng.uniform(0, size, (count, n, 2)).astype(np.float32),
        "depth": rng.uniform(1, 2, (count, size, size)).astype(np.float16),
        "rgb": rng.integers(0, 256, (count, size, size, 3)).astype(np.uint8),
        "mask": rng.random((count, size, size)) > 0.5,
        "primitive": rng.integers(0, 4, count).astype(np.int8),
        "p1": rng.uniform(0, size, (count, 2)).astype(np.float32),
        "p2": rng.uniform(0, size, (count, 2)).astype(np.float32),
        "coverage_before": rng.random(count).astype(np.float32),
        "coverage_after": rng.random(count).astype(np.float32),
        "reward": rng.random(count).astype(np.float32),
        "source": np.array(["annotated"] * count),
        "policy": np.array(["oracle"] * count),
        "garment_id": rng.integers(0, 450, count).astype(np.int32),
        "seed": np.arange(count, dtype=np.int64),
        "step": np.zeros(count, dtype=np.int32),
        "episode": np.arange(episode0, episode0 + count, dtype=np.int64),
    }


def small_collect_config(out: Path, **kw) -> CollectConfig:
    sim = coarse_sim_config(camera=CameraConfig(num_points=300))
    return CollectConfig(**{"out": str(out), "policy": "random", "batch_size": 2, "max_steps": 2, "sim": sim, **kw})


def camera_consistent_transitions(count: int) -> dict[str, np.ndarray]:
    """Fake transitions whose per-point pixels are the camera projections of their points and
    whose action pixels sit exactly on points, as the collector records them."""
    rng = np.random.default_rng(5)
    t = fake_transitions(count, n=64, size=TRANSITION_IMAGE)
    camera = Camera(CameraConfig())
    for i in range(count):
        pts = np.column_stack([rng.uniform(-0.5, 0.5, (64, 2)), rng.uniform(0.0, 0.2, 64)]).astype(np.float32)
        t["points"][i] = pts
        t["pixels"][i] = camera.project(pts)
        t["p1"][i], t["p2"][i] = t["pixels"][i][3], t["pixels"][i][40]
    t["primitive"][:] = [0, 2, 1, 3][: count] if count <= 4 else rng.integers(0, 4, count)
    t["reward"][:] = 0.5
    return t


def tiny_net(feature_dim: int = 16, global_level: bool = False) -> FCBVConfig:
    decoder = PointNet2Config(
        in_channels=3 + feature_dim,
        set_abstractions=[dict(samples=32, radius=0.3, neighbours=8, mlp=[16]), dict(samples=8, radius=0.6, neighbours=8, mlp=[32])],
        global_mlp=[32] if global_level else None,
        propagations=([dict(k=1, mlp=[32])] if global_level else []) + [dict(k=3, mlp=[32]), dict(k=3, mlp=[16])], head=[16],
    )
    return FCBVConfig(decoder=decoder, head_mlp=[16], primitive_mlp=[16], pair_mlp=[16], image_size=SIZE)


def fake_batch(count: int = 4, n: int = 100, seed: int = 0) -> dict[str, torch.Tensor]:
    """Fling (annotated, r 0.5, coverage 0.92 before it), PickPlace (self-supervised, r 0.8,
    0.70), Done (annotated, 0.95), Drag (self-supervised, r 0.4, 0.88)."""
    g = torch.Generator().manual_seed(seed)
    points = torch.rand(count, n, 3, generator=g) * torch.tensor([0.5, 0.5, 0.05])
    pixels = points[..., :2] / 0.5 * SIZE  # inside the plane
    primitive = torch.tensor([0, 2, 3, 1][:count])
    heatmaps = torch.rand(count, len(HEADS), SIZE, SIZE, generator=g) * 0.5
    valid = torch.zeros(count, len(HEADS), dtype=torch.bool)
    valid[0, 0] = True
    valid[1, 1:3] = True
    valid[3, 3] = True
    return {
        "points": points, "colors": torch.rand(count, n, 3, generator=g), "pixels": pixels,
        "primitive": primitive, "p1": pixels[:, 3], "p2": pixels[:, 40], "reward": torch.tensor([0.5, 0.8, 0.0, 0.4][:count]),
        "annotated": torch.tensor([True, False, True, False][:count]),
        "coverage_before": torch.tensor([0.92, 0.70, 0.95, 0.88][:count]), "heatmaps": heatmaps, "heatmap_valid": valid,
    }


def trained_checkpoint(features_file: Path | None, path: Path, steps: int = 1, batch_size: int = 4,
                       net: FCBVConfig | None = None, **model_args) -> tuple[FCBVNet, Path]:
    """A tiny FCBVNet (default :func:`tiny_net`) trained ``steps`` steps on the fake batch, and
    its Lightning checkpoint; ``model_args`` go to :class:`FCBVNet`."""
    torch.manual_seed(0)
    model = FCBVNet(None if features_file is None else str(features_file), net=net or tiny_net(), **model_args)
    trainer = L.Trainer(max_steps=steps, accelerator="cpu", logger=False, enable_checkpointing=False,
                        enable_progress_bar=False, enable_model_summary=False, limit_val_batches=0)
    items = [{k: v[i] for k, v in fake_batch().items()} for i in range(4)]
    trainer.fit(model, torch.utils.data.DataLoader(items, batch_size=batch_size))
    trainer.save_checkpoint(path)
    return model, path


def l_sheet(count: int, rng: np.random.Generator) -> np.ndarray:
    """Canonical (u, v, 0) samples of an L-shaped sheet with unequal arms (no rotation maps it
    onto itself)."""
    out = []
    while len(out) < count:
        u, v = rng.random(2)
        if u < 0.35 or v < 0.2:
            out.append((u, v, 0.0))
    return np.asarray(out, np.float32)


def deform(canonical: np.ndarray, state: int) -> np.ndarray:
    """A deterministic smooth deformation of the sheet (0.5 m across): a bend and a small turn."""
    angle = [0.0, 0.3, -0.3][state]
    x, y = 0.5 * canonical[:, 0] - 0.25, 0.5 * canonical[:, 1] - 0.25
    z = 0.05 * np.sin(3.0 * x + state)
    c, s = np.cos(angle), np.sin(angle)
    return np.column_stack([c * x - s * y, s * x + c * y, z]).astype(np.float32)


class SheetPairs(Dataset):
    """Two fixed deformations of one L sheet, each seen as its own point sample."""

    def __init__(self, count: int = 128, items: int = 8) -> None:
        rng = np.random.default_rng(0)
        self.canonical = [l_sheet(count, rng) for _ in range(3)]
        self.items = items

    def __len__(self) -> int:
        return self.items

    def __getitem__(self, i: int) -> dict:
        a, b = i % 2, 1 + i % 2
        ca, cb = self.canonical[a], self.canonical[b]
        out = {"same_garment": torch.tensor(True), "garment_ids": torch.tensor([0, 0])}
        for key, c, state in (("a", ca, a), ("b", cb, b)):
            out[f"points_{key}"] = torch.from_numpy(deform(c, state))
            out[f"colors_{key}"] = torch.zeros(len(c), 3)
            out[f"canonical_{key}"] = torch.from_numpy(c)
        return out


class SheetPairsData(L.LightningDataModule):
    """:class:`SheetPairs` as a DataModule (training and validation pairs alike), for ``fcbv fit``
    runs of the F_feat pre-trainer that need no simulator or pool."""

    def __init__(self, count: int = 64, items: int = 4, batch_size: int = 2) -> None:
        super().__init__()
        self.count, self.items, self.batch_size = count, items, batch_size

    def train_dataloader(self):
        return torch.utils.data.DataLoader(SheetPairs(self.count, self.items), batch_size=self.batch_size, shuffle=True)

    def val_dataloader(self):
        return torch.utils.data.DataLoader(SheetPairs(self.count, self.items), batch_size=self.batch_size)


def tiny_sim_sf_net(size: int = SIM_SF_SIZE, separate: bool = True) -> SimSFConfig:
    return SimSFConfig(decoder_widths=[16, 8, 8, 8, 8], separate_decoders=separate, head_mlp=[8], primitive_mlp=[16],
                       pair_mlp=[16], image_size=size)


class DieAtEpoch(L.Callback):
    """Writes each epoch it starts to the file ``$FCBV_TEST_EPOCHS`` and, when
    ``$FCBV_TEST_DIE_AT`` names that epoch, kills its own process with SIGKILL: a run killed
    mid-training, after the earlier epochs' checkpoints were written, for ``fcbv fit`` resume
    tests (a subprocess puts ``tests/`` on ``PYTHONPATH`` and names ``fakes.DieAtEpoch``)."""

    def on_train_epoch_start(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        import os
        import signal

        with open(os.environ["FCBV_TEST_EPOCHS"], "a") as log:
            log.write(f"{trainer.current_epoch}\n")
        if os.environ.get("FCBV_TEST_DIE_AT") == str(trainer.current_epoch):
            os.kill(os.getpid(), signal.SIGKILL)


class RecordFitStart(L.Callback):
    """Saves, as the first training batch of a fit begins (after any resume, before its first
    optimiser step), the trainer's ``global_step`` and ``current_epoch`` and the optimisers'
    states to the file ``$FCBV_TEST_FIT_START`` (``torch.save``), and the ``global_step`` and
    ``current_epoch`` a fit ends at under ``"end"``: what a resumed run started and ended from."""

    def __init__(self) -> None:
        self.record: dict | None = None

    def on_train_batch_start(self, trainer: L.Trainer, pl_module: L.LightningModule, batch, batch_idx: int) -> None:
        import copy

        if self.record is None:
            self.record = {"global_step": trainer.global_step, "epoch": trainer.current_epoch,
                           "optimizer_states": [copy.deepcopy(o.state_dict()) for o in trainer.optimizers]}

    def on_train_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        import os

        record = {**(self.record or {}), "end": {"global_step": trainer.global_step, "epoch": trainer.current_epoch}}
        torch.save(record, os.environ["FCBV_TEST_FIT_START"])


def load_example(name: str):
    """The module of ``examples/<name>.py`` (the examples are scripts, not a package)."""
    import importlib.util
    from pathlib import Path

    spec = importlib.util.spec_from_file_location(name, Path(__file__).resolve().parents[1] / "examples" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
