"""``--model`` / ``--model_version`` of ``fcbv demo`` and ``fcbv infer``: an ONNX export folder
or a zoo model, and the torch-free policy on it."""

from __future__ import annotations

from pathlib import Path

from fcbv.cli.common import UsageError, usage_errors


def onnx_model(model: str | None, version: str | None = None) -> tuple[Path, str]:
    """An export folder and its label from a folder path, a zoo name or ``None`` (the zoo's
    default model), downloaded and verified once; ``version`` a zoo version (default: the newest)."""
    from fcbv.zoo import ZooError, default_model, onnx_folder

    if model is not None and Path(model).is_dir():
        if version is not None:
            raise UsageError(f"--model_version {version}: --model {model} is an export folder, not a zoo name")
        return Path(model), str(model)
    try:
        name = model or default_model()
        return onnx_folder(name, version=version), name if version is None else f"{name} v{version}"
    except ZooError as error:
        raise UsageError(f"--model {model}: not an export folder, and {error}" if model else str(error)) from None


def onnx_policy(folder: Path):
    """The ONNX Runtime policy of an export folder; a missing or malformed export is a
    :class:`UsageError`."""
    from fcbv.policy.onnx import onnx_policy

    with usage_errors(FileNotFoundError, ValueError):
        return onnx_policy(folder)
