"""The model zoo: pretrained checkpoints by name, downloaded once, verified by sha256.

``checkpoints/manifest.json`` lists entries in the spirit of torchvision's weights: a name, a
version, the files (URL, sha256, size), the config that trained them and their metrics. URLs are
``http(s)://``, ``file://`` or relative to the manifest (the small checkpoints shipped in
``checkpoints/``, so the zoo works offline). Downloads go through pooch into
``$FCBV_HOME/models/NAME/VERSION/`` (default ``~/.cache/fcbv``): to a temporary file in the cache,
checked against the sha256, then renamed, so a mismatch or an interrupted download never leaves a
file in the cache; a cached file with the right hash is reused. Nothing here imports torch.
"""

from __future__ import annotations

import json
import os
import re
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import unquote, urljoin, urlparse

#: Default manifest: the repository's ``checkpoints/manifest.json`` (``$FCBV_ZOO_MANIFEST`` overrides).
DEFAULT_MANIFEST = Path(__file__).resolve().parents[3] / "checkpoints" / "manifest.json"


class ZooError(Exception):
    """A missing entry, an unreadable manifest or a failed/rejected download, named."""


#: A manifest's names, versions and file names become folder and file names in the cache and in
#: the zoo's folder: one path component each, starting with a letter or digit (so never ``..``).
PATH_COMPONENT = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]*")


def path_component(value, what: str) -> str:
    """``value`` as a string if it is one safe path component (:data:`PATH_COMPONENT`), else a
    :class:`ZooError` naming ``what`` it is."""
    text = str(value)
    if not PATH_COMPONENT.fullmatch(text):
        raise ZooError(f"{what} {text!r} is not a plain file or folder name (letters, digits, '.', '-', '_'; "
                       f"no '/', no leading '.'): refused, it could point outside the zoo")
    return text


@dataclass(frozen=True)
class ModelFile:
    name: str  # file name in the cache
    url: str  # http(s)://, file://, or relative to the manifest
    sha256: str
    size: int  # bytes


@dataclass(frozen=True)
class ModelEntry:
    name: str
    version: str
    description: str
    files: tuple[ModelFile, ...]
    config: str = ""  # the config that trained it
    metrics: dict = field(default_factory=dict)
    kind: str = "fcbv"  # fcbv (FCBV-Net checkpoint [+ ONNX graphs]) | features (F_feat export)


def manifest_path() -> Path:
    return Path(os.environ.get("FCBV_ZOO_MANIFEST", DEFAULT_MANIFEST))


def cache_dir() -> Path:
    return Path(os.environ.get("FCBV_HOME", Path.home() / ".cache" / "fcbv"))


def read_manifest(path: str | Path | None = None) -> list[ModelEntry]:
    path = Path(path) if path is not None else manifest_path()
    try:
        data = json.loads(path.read_text())
        base = path.resolve().parent.as_uri() + "/"
        entries = []
        for e in data["models"]:
            name = path_component(e["name"], f"{path}: model name")
            version = path_component(e["version"], f"{path}: {name}: version")
            files = tuple(ModelFile(path_component(f["name"], f"{path}: {name}: file name"), urljoin(base, f["url"]),
                                    f["sha256"].lower(), int(f["size"])) for f in e["files"])
            entries.append(ModelEntry(name, version, e.get("description", ""), files, e.get("config", ""),
                                      e.get("metrics", {}), e.get("kind", "fcbv")))
    except FileNotFoundError:
        raise ZooError(f"{path}: no model-zoo manifest (set FCBV_ZOO_MANIFEST)") from None
    except (json.JSONDecodeError, KeyError, TypeError, ValueError) as error:
        raise ZooError(f"{path}: not a valid model-zoo manifest ({error})") from None
    return entries


def list_models(manifest: str | Path | None = None) -> list[ModelEntry]:
    return read_manifest(manifest)


def get_entry(name: str, manifest: str | Path | None = None) -> ModelEntry:
    entries = read_manifest(manifest)
    for entry in entries:
        if entry.name == name:
            return entry
    raise ZooError(f"no model {name!r} in the zoo; available: {', '.join(e.name for e in entries) or 'none'}")


def _copy_file_url(url: str, output_file, pooch=None) -> None:
    """pooch downloader for ``file://`` URLs (pooch itself speaks http, ftp, sftp and doi)."""
    source = Path(unquote(urlparse(url).path))
    if not source.is_file():
        raise ZooError(f"{url}: no such file")
    if isinstance(output_file, (str, Path)):
        with open(source, "rb") as src, open(output_file, "wb") as dst:
            shutil.copyfileobj(src, dst)
    else:
        with open(source, "rb") as src:
            shutil.copyfileobj(src, output_file)


def download(name: str, manifest: str | Path | None = None, cache: str | Path | None = None, progress: bool = False) -> dict[str, Path]:
    """The entry's files in the cache (downloaded and verified if not there yet): ``{file name: path}``."""
    import pooch

    entry = get_entry(name, manifest)
    folder = Path(cache) if cache is not None else cache_dir()
    folder = folder / "models" / entry.name / entry.version
    out = {}
    for f in entry.files:
        downloader = _copy_file_url if f.url.startswith("file://") else None
        if downloader is None and progress:
            downloader = pooch.HTTPDownloader(progressbar=True)
        try:
            path = pooch.retrieve(f.url, known_hash=f"sha256:{f.sha256}", fname=f.name, path=folder, downloader=downloader)
        except ValueError as error:  # pooch's hash mismatch names both hashes
            raise ZooError(f"{entry.name}/{f.name}: rejected, the download does not match the manifest ({error})") from None
        except Exception as error:  # network and file errors
            if isinstance(error, ZooError):
                raise
            raise ZooError(f"{entry.name}/{f.name}: download from {f.url} failed ({error})") from None
        out[f.name] = Path(path)
    return out


def default_model(manifest: str | Path | None = None) -> str:
    """The manifest's ``default`` model (what ``fcbv demo`` runs; ``fcbv zoo add`` sets it)."""
    path = Path(manifest) if manifest is not None else manifest_path()
    entries = read_manifest(path)
    name = json.loads(path.read_text()).get("default")
    if name is None:
        if not entries:
            raise ZooError(f"{path}: the zoo lists no models yet (fcbv zoo add puts one in)")
        name = entries[0].name
    return name


def onnx_folder(name: str, manifest: str | Path | None = None, cache: str | Path | None = None) -> Path:
    """The folder of a zoo model's ONNX export (downloaded and verified once), for
    :func:`fcbv.policy.onnx.onnx_policy`."""
    files = download(name, manifest, cache)
    missing = [f for f in ("scores.onnx", "pair_value.onnx", "policy.json") if f not in files]
    if missing:
        raise ZooError(f"{name}: the entry has no ONNX export (missing {', '.join(missing)})")
    return files["scores.onnx"].parent


#: What :func:`load` returns per back end.
BACKENDS = ("torch", "onnx")


def load(name: str, manifest: str | Path | None = None, cache: str | Path | None = None, backend: str = "torch"):
    """Download (once) and load a zoo model. ``backend="torch"``: an FCBV-Net checkpoint as a
    :class:`~fcbv.models.fcbv_net.FCBVNet` (read with ``weights_only``), an F_feat export frozen;
    ``backend="onnx"``: the FCBV-Net policy on ONNX Runtime
    (:func:`fcbv.policy.onnx.onnx_policy`, torch is never imported)."""
    if backend not in BACKENDS:
        raise ZooError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    entry = get_entry(name, manifest)
    if backend == "onnx":
        if entry.kind != "fcbv":
            raise ZooError(f"{name}: a {entry.kind} entry has no ONNX policy")
        from fcbv.policy.onnx import onnx_policy

        return onnx_policy(onnx_folder(name, manifest, cache))
    files = download(name, manifest, cache)
    if entry.kind == "features":
        from fcbv.models.features import load_frozen_features

        return load_frozen_features(next(p for n, p in files.items() if n.endswith(".pt")))
    from fcbv.models.fcbv_net import FCBVNet

    checkpoint = next((p for n, p in files.items() if n.endswith(".ckpt")), None)
    if checkpoint is None:
        raise ZooError(f"{name}: no .ckpt file among {sorted(files)}")
    return FCBVNet.load_checkpoint(checkpoint)


def file_entry(path: str | Path, url: str | None = None) -> dict:
    """A manifest ``files`` item for a local file (its sha256 and size)."""
    from fcbv.io import sha256_of

    path = Path(path)
    return {"name": path.name, "url": url or path.name, "sha256": sha256_of(path), "size": path.stat().st_size}
