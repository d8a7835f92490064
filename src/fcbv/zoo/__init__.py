"""The model zoo: pretrained models by name and version, downloaded once, verified by sha256.

``checkpoints/manifest.json`` lists entries in the spirit of torchvision's weights: a name, a
version, the files (URL, sha256, size), the config that trained them and their metrics. One name
may have several versions side by side; :func:`load`, :func:`download` and :func:`onnx_folder`
take ``version=`` and default to the newest (versions compare as numbers where they are
numbers: ``10`` is newer than ``9``).

Where files come from: absolute URLs (``https://``, ``http://``, ``file://``) as written;
relative ones against the zoo's *base URL*: ``base_url=`` if given, else ``$FCBV_ZOO_URL``, else
the manifest's ``base_url`` key, else the manifest's folder (the small models shipped in
``checkpoints/``). A base URL is an ``http(s)://`` address or a local folder (a mirror).

Where they go: ``$FCBV_HOME/models/NAME/VERSION/`` (else ``$XDG_CACHE_HOME/fcbv``, else
``~/.cache/fcbv``). A download is streamed into ``downloads/`` of the cache (resumed with HTTP
Range when a connection drops, :mod:`fcbv.zoo.fetch`), checked against the sha256 by pooch and
only then renamed into the model's folder, so a mismatch or an interrupted download never leaves
a file there; a cached file with the right hash is reused. With ``$FCBV_OFFLINE=1`` nothing is
fetched over the network: files come from the cache or a local folder, and a missing one is an
error that names it. :func:`clear` removes cached files and nothing else. Nothing here imports
torch.
"""

from __future__ import annotations

from pathlib import Path

from fcbv.zoo.hub import *  # noqa: F401,F403  the manifest, cache and download layer
from fcbv.zoo.hub import ModelEntry, ZooError, get_entry, download, features_export, onnx_folder


#: What :func:`load` returns per back end.
BACKENDS = ("torch", "onnx")


def load(name: str, manifest: str | Path | None = None, cache: str | Path | None = None, backend: str = "torch", *,
         version: str | None = None, base_url: str | None = None, offline: bool | None = None):
    """Download (once) and load a zoo model at ``version`` (default: the newest).
    ``backend="torch"``: an FCBV-Net checkpoint as a :class:`~fcbv.models.fcbv_net.FCBVNet`
    (read with ``weights_only``), an F_feat export frozen; ``backend="onnx"``: the FCBV-Net
    policy on ONNX Runtime (:func:`fcbv.policy.onnx.onnx_policy`, torch is never imported).
    ``base_url`` and ``offline`` as in :func:`download`."""
    if backend not in BACKENDS:
        raise ZooError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    entry = get_entry(name, manifest, version, base_url)
    where = {"version": entry.version, "base_url": base_url, "offline": offline}
    if backend == "onnx":
        if entry.kind != "fcbv":
            raise ZooError(f"{entry.label}: a {entry.kind} entry has no ONNX policy")
        from fcbv.policy.onnx import onnx_policy

        return onnx_policy(onnx_folder(name, manifest, cache, **where))
    if entry.kind == "features":
        from fcbv.models.features import load_frozen_features

        return load_frozen_features(features_export(name, manifest, cache, **where)[1])
    files = download(name, manifest, cache, **where)
    from fcbv.models.fcbv_net import FCBVNet

    checkpoint = next((p for n, p in files.items() if n.endswith(".ckpt")), None)
    if checkpoint is None:
        raise ZooError(f"{entry.label}: no .ckpt file among {sorted(files)}")
    return FCBVNet.load_checkpoint(checkpoint)
