"""The ONNX Runtime back end: the exported graphs with numpy and onnxruntime only (no torch).

``OnnxPolicy(folder)`` has the same ``act(observation) -> Action`` as the torch policy and the
same selection code (:mod:`fcbv.policy.select`); the farthest-point samples the graphs take are
computed here in numpy (:mod:`fcbv.policy.sampling`), exactly as the torch model computes them.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from fcbv.policy.sampling import graph_samples, level_names
from fcbv.policy.select import PolicyConfig, SelectingPolicy

#: ``policy.json``'s format tag, written by :mod:`fcbv.policy.export`.
EXPORT_FORMAT = "fcbv-onnx/1"
#: The ``policy.json`` keys the back end reads.
SPEC_KEYS = ("num_points", "feature_samples", "decoder_samples", "inputs")


class OnnxBackend:
    """Scores clouds with ``scores.onnx`` and pairs with ``pair_value.onnx`` from an export folder.

    Args:
        folder: An export folder (``fcbv export``).
        providers: ONNX Runtime execution providers (default: CPU).
        threads: Intra-op threads per session; 0 lets ONNX Runtime choose (one per physical
            core). Sessions run with every graph optimisation and sequential execution: the
            graphs are one chain of large kernels, so parallel branches gain nothing.
    """

    def __init__(self, folder: str | Path, providers: list[str] | None = None, threads: int = 0) -> None:
        import onnx
        import onnxruntime as ort

        folder = Path(folder)
        spec_path = folder / "policy.json"
        if not spec_path.is_file():
            raise FileNotFoundError(f"{spec_path}: not an fcbv ONNX export (write one with fcbv export)")
        try:
            self.spec = json.loads(spec_path.read_text())
        except ValueError as error:
            raise ValueError(f"{spec_path}: not valid JSON ({error})") from None
        if not isinstance(self.spec, dict) or self.spec.get("format") != EXPORT_FORMAT:
            found = self.spec.get("format") if isinstance(self.spec, dict) else type(self.spec).__name__
            raise ValueError(f"{spec_path}: format {found!r}, expected {EXPORT_FORMAT!r}")
        missing = [key for key in SPEC_KEYS if key not in self.spec]
        if missing:
            raise ValueError(f"{spec_path}: lacks {', '.join(missing)} (export it again with fcbv export)")
        if threads < 0:
            raise ValueError(f"threads must be >= 0 (0: ONNX Runtime's default), got {threads}")
        options = ort.SessionOptions()
        options.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
        options.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
        options.intra_op_num_threads = threads
        providers = providers or ["CPUExecutionProvider"]
        self.sessions = {}
        for name in ("scores", "pair_value"):
            path = folder / f"{name}.onnx"
            try:
                onnx.checker.check_model(str(path))  # a downloaded graph is checked before use
            except Exception as error:
                raise ValueError(f"{path}: not a valid ONNX graph ({error})") from None
            self.sessions[name] = ort.InferenceSession(str(path), options, providers=providers)
        self.num_points = int(self.spec["num_points"])

    def scores(self, points: np.ndarray, colors: np.ndarray, pixels: np.ndarray) -> dict[str, np.ndarray]:
        if points.shape[1] != self.num_points:
            raise ValueError(f"the graphs take {self.num_points} points, got {points.shape[1]}; set PolicyConfig.num_points")
        features, decoder = self.spec["feature_samples"], self.spec["decoder_samples"]
        samples = dict(zip(level_names(features, decoder), graph_samples(points, features, decoder)))
        feed = {"points": points.astype(np.float32), "colors": colors.astype(np.float32), "pixels": pixels.astype(np.float32)}
        feed.update((name, samples[name]) for name in self.spec["inputs"][3:])  # levels shared by both networks: one input
        names = [output.name for output in self.sessions["scores"].get_outputs()]
        return dict(zip(names, self.sessions["scores"].run(None, feed)))  # logits, q, descriptors[, coverage]

    def pair_values(self, first: np.ndarray, second: np.ndarray) -> np.ndarray:
        return self.sessions["pair_value"].run(None, {"first": first.astype(np.float32), "second": second.astype(np.float32)})[0]


def onnx_policy(folder: str | Path, config: PolicyConfig | None = None, points: bool = False) -> SelectingPolicy:
    """The FCBV-Net policy of an export folder on ONNX Runtime; clouds are resampled to the
    graphs' N. Without ``config`` it selects with the settings the export records (its
    ``policy.json`` ``selection``: those the model was evaluated with), else the defaults.
    ``points``: its actions carry their 3D points (:class:`SelectingPolicy`)."""
    backend = OnnxBackend(folder)
    if config is None:
        recorded = backend.spec.get("selection") or {}
        try:
            config = PolicyConfig(**recorded)
        except TypeError as error:
            raise ValueError(f"{Path(folder) / 'policy.json'}: selection {recorded}: {error}") from None
    if config.num_points is None:
        config = PolicyConfig(**{**config.__dict__, "num_points": backend.num_points})
    return SelectingPolicy(backend, config, points=points)
