"""``fcbv export``: FCBV-Net as two ONNX graphs for torch-free inference.

- ``scores.onnx``: ``points (B, N, 3)``, ``colors (B, N, 3)``, ``pixels (B, N, 2)`` and the
  farthest-point samples of every distinct set-abstraction level of F_feat and of the value
  decoder (``feature_level_k``, ``decoder_level_k``, ``(B, S_k)`` int64, computed outside the
  graph by :mod:`fcbv.policy.sampling`: an FPS loop would unroll into thousands of nodes; a
  decoder level equal to F_feat's is not a second input, :func:`sample_inputs`) ->
  ``logits (B, 4)``, ``q (B, 4, N)``, ``descriptors (B, 4, N, 11)`` and, from a network with a
  coverage head, ``coverage (B,)``. F_feat + ValueDecoderPN++ + the primitive (and coverage) head.
- ``pair_value.onnx``: NN_Q, ``first (P, 11)``, ``second (P, 11)`` -> ``value (P,)``.

Batch and pair axes are dynamic; N is fixed at export. The set abstractions are exported with
dense grouping (:func:`fcbv.models.pointnet2.set_grouping`; docs/inference.md says why) and the
feature propagations' first layers before their interpolation (:func:`fcbv.models.pointnet2.set_propagation_order`).
``policy.json`` says what the graphs expect: N, the sample counts, the graph's inputs, the
camera the pixels come from, the normalisation.
PyG's ``PointNetConv`` exports only with the dynamo exporter (opset 18).
``fcbv export`` and ``fcbv zoo add`` log the folder to W&B as a model artifact (:func:`log_export`).
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Sequence

import numpy as np
import torch
from torch import Tensor, nn

from fcbv.io import atomic_write_bytes, sha256_of
from fcbv.vocabulary import HEADS, PRIMITIVE_NAMES
from fcbv.models.fcbv_net import FCBVNet
from fcbv.models.pointnet2 import set_grouping, set_propagation_order
from fcbv.policy.onnx import EXPORT_FORMAT
from fcbv.policy.sampling import graph_samples, level_names
from fcbv.policy.select import COVERAGE, SCORES
from fcbv.wandb_run import artifact_name, folder_name, log_run


class ScoresGraph(nn.Module):
    """FCBVNet's observation-to-scores path with the samples fed in, one input per distinct
    level (:func:`sample_inputs`), so that the levels F_feat and the decoder share are one graph
    input and ONNX Runtime's common-subexpression elimination computes their neighbourhoods
    once. Set abstractions group densely (:data:`~fcbv.models.pointnet2.GROUPINGS`): the same
    arithmetic as PyG's scatter-max, without ScatterElements. Feature propagations project
    before they interpolate (:data:`~fcbv.models.pointnet2.PROPAGATION_ORDERS`): the same map,
    with the coarse part of each first layer run on the coarse points."""

    def __init__(self, model: FCBVNet) -> None:
        super().__init__()
        self.model = set_propagation_order(set_grouping(model, "dense"), "project_first")
        _, self.slots = sample_inputs(*sample_counts(model))
        self.feature_levels = len(model.features.extractor.network.abstractions)

    def forward(self, points: Tensor, colors: Tensor, pixels: Tensor, *samples: Tensor):
        levels = [samples[k] for k in self.slots]
        out = self.model(points, colors, pixels, levels[: self.feature_levels], levels[self.feature_levels :])
        return tuple(out[name] for name in self.outputs)

    @property
    def outputs(self) -> list[str]:
        """The graph's outputs: ``logits``, ``q``, ``descriptors``, and ``coverage`` where the
        network has a coverage head."""
        return [*SCORES, *([COVERAGE] if self.model.coverage_head is not None else [])]


class PairGraph(nn.Module):
    def __init__(self, model: FCBVNet) -> None:
        super().__init__()
        self.model = model

    def forward(self, first: Tensor, second: Tensor) -> Tensor:
        return self.model.pair_values(first, second)


def sample_counts(model: FCBVNet) -> tuple[list[int], list[int]]:
    return ([sa.config.samples for sa in model.features.extractor.network.abstractions],
            [sa.config.samples for sa in model.decoder.trunk.abstractions])


def sample_inputs(feature_samples: Sequence[int], decoder_samples: Sequence[int]) -> tuple[list[str], list[int]]:
    """The graph's sample inputs, one per distinct level, and for every level (F_feat's, then the
    decoder's) the index of the input it reads. A decoder level whose sample counts up to it
    equal F_feat's is the same set of points (:func:`fcbv.policy.sampling.level_samples`) and
    reads F_feat's input."""
    keys = [tuple(feature_samples[: k + 1]) for k in range(len(feature_samples))]
    keys += [tuple(decoder_samples[: k + 1]) for k in range(len(decoder_samples))]
    names, slots, known = [], [], {}
    for name, key in zip(level_names(feature_samples, decoder_samples), keys):
        if key not in known:
            known[key] = len(names)
            names.append(name)
        slots.append(known[key])
    return names, slots


def example_inputs(num_points: int, image_size: int, batch: int = 2, seed: int = 0) -> tuple[np.ndarray, ...]:
    """A plausible cloud (a 0.5 m patch, its pixels at 1 cm per pixel) to trace with."""
    rng = np.random.default_rng(seed)
    xyz = np.column_stack([rng.uniform(-0.25, 0.25, (batch * num_points, 2)), rng.uniform(0, 0.05, batch * num_points)])
    points = xyz.reshape(batch, num_points, 3).astype(np.float32)
    pixels = np.stack([image_size / 2 + 100 * points[..., 0], image_size / 2 - 100 * points[..., 1]], -1).astype(np.float32)
    colors = rng.random((batch, num_points, 3), dtype=np.float32)
    return points, colors, pixels


def export_onnx(checkpoint: str | Path, out: str | Path, num_points: int, camera: dict | None = None,
                selection: dict | None = None) -> Path:
    """Write ``scores.onnx``, ``pair_value.onnx`` and ``policy.json`` into ``out`` (each
    atomically); every graph is checked with ``onnx.checker`` and against torch on an example.

    ``selection``: :class:`~fcbv.policy.select.PolicyConfig` fields the model was evaluated with
    (e.g. ``{"min_grasp_width": 0.4}``), kept in ``policy.json``; :func:`fcbv.policy.onnx.onnx_policy`
    selects with them unless given a config. Checked here: an unknown field or a bad value is an
    error before anything is written.
    """
    import onnx
    from torch.export import Dim

    from fcbv.policy.select import PolicyConfig

    selection = dict(selection or {})
    selection.pop("num_points", None)  # the graphs' N, below
    try:
        PolicyConfig(**selection)
    except TypeError as error:
        raise ValueError(f"selection: {error} (fields of PolicyConfig)") from None

    model = FCBVNet.load_checkpoint(checkpoint)
    if not hasattr(model.features, "extractor"):
        raise ValueError(f"{checkpoint}: input_features {model.hparams.input_features!r} has no F_feat to export; "
                         "the ONNX policy needs a model with F_feat (input_features f_feat or random)")
    feature_samples, decoder_samples = sample_counts(model)
    if num_points < max(feature_samples + decoder_samples):
        raise ValueError(f"num_points {num_points} is below the first set abstraction's {max(feature_samples + decoder_samples)} samples")
    size = model.net_config.image_size
    points, colors, pixels = example_inputs(num_points, size)
    every_level = dict(zip(level_names(feature_samples, decoder_samples), graph_samples(points, feature_samples, decoder_samples)))
    sample_names, _ = sample_inputs(feature_samples, decoder_samples)
    samples = [every_level[name] for name in sample_names]
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    batch = Dim("batch", min=1, max=1024)
    pairs = Dim("pairs", min=1, max=1 << 20)
    tensors = [torch.from_numpy(a) for a in (points, colors, pixels, *samples)]
    names = ["points", "colors", "pixels", *sample_names]
    scores = ScoresGraph(model).eval()
    with torch.no_grad():
        _export(scores, tuple(tensors), out / "scores.onnx", names, scores.outputs,
                {"points": {0: batch}, "colors": {0: batch}, "pixels": {0: batch}, "samples": tuple({0: batch} for _ in sample_names)})
        d = scores(*tensors)[2][:, 0].reshape(-1, model.net_config.descriptor_dim)[:8]
        _export(PairGraph(model).eval(), (d, d.flip(0)), out / "pair_value.onnx", ["first", "second"], ["value"],
                {"first": {0: pairs}, "second": {0: pairs}})
    for name in ("scores.onnx", "pair_value.onnx"):
        onnx.checker.check_model(str(out / name))
    spec = {
        "format": EXPORT_FORMAT,
        "num_points": num_points,
        "image_size": size,
        "feature_samples": feature_samples,
        "decoder_samples": decoder_samples,
        "inputs": names,
        "outputs": scores.outputs,
        "heads": list(HEADS),
        "primitives": list(PRIMITIVE_NAMES),
        "rgb": {"range": [0, 1], "mean": model.net_config.rgb_mean, "std": model.net_config.rgb_std},
        "points": "metres, world frame of the overhead camera (z up); pixels: continuous (u, v) of that camera",
        "camera": camera or {},
        "selection": selection,
        "checkpoint": Path(checkpoint).name,
    }
    atomic_write_bytes(out / "policy.json", lambda f: f.write(json.dumps(spec, indent=1).encode()))
    return out


def _export(module: nn.Module, args: tuple, path: Path, inputs: list[str], outputs: list[str], dynamic: dict) -> None:
    """``torch.onnx.export`` (dynamo) into a temporary file, then the graph without the
    exporter's per-node debug metadata (module paths, FX nodes: a fifth of the file) written
    whole or not at all (:func:`fcbv.io.atomic_write_bytes`)."""
    import onnx

    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".export.tmp")  # the exporter writes a path
    os.close(fd)
    try:
        torch.onnx.export(module, args, tmp, dynamo=True, input_names=inputs, output_names=outputs, dynamic_shapes=dynamic,
                          external_data=False, verbose=False)
        graph = onnx.load(tmp)
    finally:
        Path(tmp).unlink(missing_ok=True)
    for node in graph.graph.node:
        del node.metadata_props[:]
        node.doc_string = ""
    data = graph.SerializeToString()
    atomic_write_bytes(path, lambda f: f.write(data))


def export_metadata(folder: str | Path, checkpoint: str | Path) -> dict:
    """What an export folder's model artifact records: its ``policy.json`` (N, sample counts,
    inputs, camera, normalisation, ``selection``), the source checkpoint's path and sha256."""
    spec = json.loads((Path(folder) / "policy.json").read_text())
    return {**spec, "checkpoint_path": str(checkpoint), "checkpoint_sha256": sha256_of(Path(checkpoint))}


def log_export(folder: str | Path, checkpoint: str | Path, *, name: str | None = None, job_type: str = "export",
               metadata: dict | None = None) -> bool:
    """An export folder (every file in it) as a W&B artifact of type ``model``, named ``name``
    (default: the folder's last part), in a run of group and job type ``job_type``
    (:func:`fcbv.wandb_run.log_run`: offline by default, its files under ``WANDB_DIR`` or the
    working directory's ``wandb/``; nothing with ``WANDB_MODE=disabled``; a W&B error is one
    warning line). The artifact's metadata, also the run's config, is :func:`export_metadata`
    updated with ``metadata``. Returns whether it was logged."""
    folder = Path(folder)
    name = name or folder_name(folder)

    def log(wandb, run) -> None:
        recorded = {**export_metadata(folder, checkpoint), **(metadata or {})}
        run.config.update(recorded)
        artifact = wandb.Artifact(artifact_name(name), type="model", metadata=recorded)
        artifact.add_dir(str(folder))
        run.log_artifact(artifact)

    return log_run(f"export {folder}", log, name=name, group=job_type, job_type=job_type)
