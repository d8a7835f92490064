"""The zoo's manifest, cache and downloads: entries by name and version, their files fetched
once and verified by sha256, and the F_feat and training-checkpoint references (``zoo:NAME``).
Everything of :mod:`fcbv.zoo` but :func:`fcbv.zoo.load`, which builds models; this module
imports no model code, so the models and policies may resolve a ``zoo:`` reference through it.
"""

from __future__ import annotations

import json
import os
import re
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import urljoin, urlparse

#: Default manifest: the shipped ``checkpoints/manifest.json``, the checkout's or the installed package's copy
#: (``$FCBV_ZOO_MANIFEST`` overrides).
DEFAULT_MANIFEST = Path("checkpoints") / "manifest.json"  # a shipped resource (fcbv.config.resource)

#: Environment variables the zoo reads.
ENV_MANIFEST, ENV_URL, ENV_OFFLINE, ENV_HOME = "FCBV_ZOO_MANIFEST", "FCBV_ZOO_URL", "FCBV_OFFLINE", "FCBV_HOME"
#: Values of ``$FCBV_OFFLINE`` (case-insensitive).
TRUE_WORDS, FALSE_WORDS = ("1", "true", "yes", "on"), ("", "0", "false", "no", "off")
#: Schemes a base URL may have (a folder is turned into ``file://``).
BASE_URL_SCHEMES = ("http", "https", "file")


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
    url: str  # resolved: http(s):// or file://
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
    kind: str = "fcbv"  # fcbv (FCBV-Net checkpoint [+ ONNX graphs]) | features (F_feat export [+ training checkpoint])
    #: A features entry shipped by ``fcbv zoo add-features``: ``checkpoint`` (the file name of
    #: the resumable Lightning checkpoint), ``export`` (of the frozen F_feat), ``model_class``,
    #: ``epoch``, ``global_step``; empty for other entries.
    training: dict = field(default_factory=dict)

    @property
    def label(self) -> str:
        """``NAME v VERSION`` for messages."""
        return f"{self.name} v{self.version}"


def version_key(version: str) -> tuple:
    """Sort key of a version: digit runs compare as numbers (``"10"`` after ``"9"``,
    ``"1.10"`` after ``"1.9"``), other runs as text."""
    return tuple((0, int(part), "") if part.isdigit() else (1, 0, part) for part in re.findall(r"\d+|\D+", str(version)))


def manifest_path() -> Path:
    """The manifest in use: ``$FCBV_ZOO_MANIFEST``, else :data:`DEFAULT_MANIFEST`."""
    if os.environ.get(ENV_MANIFEST):
        return Path(os.environ[ENV_MANIFEST])
    from fcbv.config import REPO_ROOT, resource

    return resource(DEFAULT_MANIFEST) or REPO_ROOT / DEFAULT_MANIFEST  # the latter: named in the error that it is missing


def cache_dir() -> Path:
    """The zoo's cache: ``$FCBV_HOME``, else ``$XDG_CACHE_HOME/fcbv`` (when absolute, as the XDG
    spec asks), else ``~/.cache/fcbv``."""
    if os.environ.get(ENV_HOME):
        return Path(os.environ[ENV_HOME]).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME")
    if xdg and Path(xdg).is_absolute():
        return Path(xdg) / "fcbv"
    return Path.home() / ".cache" / "fcbv"


def is_offline() -> bool:
    """``$FCBV_OFFLINE`` as a flag (1/true/yes/on or 0/false/no/off; unset is off)."""
    value = os.environ.get(ENV_OFFLINE, "").strip().lower()
    if value in TRUE_WORDS:
        return True
    if value in FALSE_WORDS:
        return False
    raise ZooError(f"{ENV_OFFLINE}={os.environ[ENV_OFFLINE]!r}: expected 1 (offline) or 0")


def base_url_of(value: str, source: str = "zoo base URL", relative_to: str | None = None) -> str:
    """A base URL with its trailing ``/``: an ``http(s)://`` or ``file://`` address as given, a
    folder as ``file://`` (relative folders against ``relative_to``, a base URL, else the
    working directory). Errors name the ``source`` of the value."""
    text = str(value).strip()
    scheme = urlparse(text).scheme.lower()
    if scheme in BASE_URL_SCHEMES:
        if scheme != "file" and not urlparse(text).netloc:
            raise ZooError(f"{source} {value!r} names no host")
        return text.rstrip("/") + "/"
    if scheme and len(scheme) > 1:  # one letter: a Windows drive
        raise ZooError(f"{source} {value!r}: expected an https:// (or http://, file://) address or a folder")
    if relative_to is not None and not Path(text).expanduser().is_absolute():
        return urljoin(relative_to, text.rstrip("/") + "/")
    return Path(text).expanduser().resolve().as_uri() + "/"


def zoo_base_url(path: Path, data: dict, base_url: str | None = None) -> str:
    """Where a manifest's relative URLs point: ``base_url``, ``$FCBV_ZOO_URL``, the manifest's
    ``base_url`` key (relative to its folder), or its folder, first one set."""
    folder = path.resolve().parent.as_uri() + "/"
    if base_url:
        return base_url_of(base_url, "base URL")
    if os.environ.get(ENV_URL):
        return base_url_of(os.environ[ENV_URL], ENV_URL)
    if data.get("base_url"):
        return base_url_of(data["base_url"], f"{path}: base_url", relative_to=folder)
    return folder


def base_url(manifest: str | Path | None = None, base_url: str | None = None) -> str:
    """The base URL a manifest's relative file URLs resolve against (:func:`zoo_base_url`)."""
    path = Path(manifest) if manifest is not None else manifest_path()
    return zoo_base_url(path, _read_json(path), base_url)


def _read_json(path: Path) -> dict:
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise ZooError(f"{path}: no model-zoo manifest (set {ENV_MANIFEST})") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as error:
        raise ZooError(f"{path}: not a valid model-zoo manifest ({error})") from None
    if not isinstance(data, dict) or not isinstance(data.get("models"), list):
        raise ZooError(f"{path}: not a valid model-zoo manifest (no 'models' list)")
    return data


def _entry(e: dict, path: Path, base: str) -> ModelEntry:
    name = path_component(e["name"], f"{path}: model name")
    version = path_component(e["version"], f"{path}: {name}: version")
    files = tuple(ModelFile(path_component(f["name"], f"{path}: {name}: file name"), urljoin(base, f["url"]),
                            f["sha256"].lower(), int(f["size"])) for f in e["files"])
    training = e.get("training") or {}
    if not isinstance(training, dict):
        raise TypeError(f"{name}: 'training' must be a mapping, got {type(training).__name__}")
    return ModelEntry(name, version, e.get("description", ""), files, e.get("config", ""), e.get("metrics", {}), e.get("kind", "fcbv"),
                      training)


def read_manifest(path: str | Path | None = None, base_url: str | None = None) -> list[ModelEntry]:
    """Every entry (each version of each name) of a manifest, URLs resolved (:func:`zoo_base_url`).
    A manifest written before versions sat side by side (one entry per name) reads the same."""
    path = Path(path) if path is not None else manifest_path()
    data = _read_json(path)
    base = zoo_base_url(path, data, base_url)
    try:
        entries = [_entry(e, path, base) for e in data["models"]]
    except (KeyError, TypeError, ValueError, AttributeError) as error:
        raise ZooError(f"{path}: not a valid model-zoo manifest ({error!r})") from None
    seen = set()
    for e in entries:
        if (e.name, e.version) in seen:
            raise ZooError(f"{path}: not a valid model-zoo manifest ({e.label} is listed twice)")
        seen.add((e.name, e.version))
    return entries


def list_models(manifest: str | Path | None = None, base_url: str | None = None) -> list[ModelEntry]:
    """Every entry of the zoo, grouped by name (in manifest order), newest version first."""
    entries = read_manifest(manifest, base_url)
    names = list(dict.fromkeys(e.name for e in entries))
    return [e for name in names for e in sorted((e for e in entries if e.name == name), key=lambda e: version_key(e.version), reverse=True)]


def versions(name: str, manifest: str | Path | None = None) -> list[str]:
    """The versions of ``name`` in the zoo, newest first."""
    return [e.version for e in list_models(manifest) if e.name == name]


def get_entry(name: str, manifest: str | Path | None = None, version: str | None = None, base_url: str | None = None) -> ModelEntry:
    """The entry of ``name`` at ``version`` (default: its newest)."""
    entries = list_models(manifest, base_url)
    same = [e for e in entries if e.name == name]
    if not same:
        names = list(dict.fromkeys(e.name for e in entries))
        raise ZooError(f"no model {name!r} in the zoo; available: {', '.join(names) or 'none'}")
    if version is None:
        return same[0]
    for entry in same:
        if entry.version == str(version):
            return entry
    raise ZooError(f"{name} has no version {str(version)!r}; versions: {', '.join(e.version for e in same)}")


def model_cache(entry: ModelEntry, cache: str | Path | None = None) -> Path:
    """The folder a zoo entry's files are cached in: ``CACHE/models/NAME/VERSION``."""
    return (Path(cache) if cache is not None else cache_dir()) / "models" / entry.name / entry.version


def partial_path(entry: ModelEntry, f: ModelFile, cache: str | Path | None = None) -> Path:
    """Where an interrupted download of ``f`` keeps its bytes until it resumes: named after the
    expected sha256, so a changed file never resumes from another's bytes."""
    root = Path(cache) if cache is not None else cache_dir()
    return root / "downloads" / entry.name / entry.version / f"{f.name}.{f.sha256[:16]}.part"


def is_cached(entry: ModelEntry, f: ModelFile, cache: str | Path | None = None, verify: bool = True) -> bool:
    """Whether ``f`` is in the cache with its size (and, with ``verify``, its sha256)."""
    from fcbv.io import sha256_of

    path = model_cache(entry, cache) / f.name
    if not path.is_file() or path.stat().st_size != f.size:
        return False
    return not verify or sha256_of(path) == f.sha256


def _downloader(entry: ModelEntry, f: ModelFile, cache: str | Path | None, progress: bool):
    from fcbv.zoo.fetch import ResumableDownload, copy_file_url

    scheme = urlparse(f.url).scheme.lower()
    if scheme == "file":
        return copy_file_url
    if scheme in ("http", "https"):
        return ResumableDownload(partial_path(entry, f, cache), f.size, f"{entry.name}/{f.name}", progress=progress)
    raise ZooError(f"{entry.name}/{f.name} (v{entry.version}): URL {f.url!r}: the zoo fetches http(s):// and file:// URLs only")


def _check_offline(entry: ModelEntry, cache: str | Path | None, files: tuple[ModelFile, ...] | None = None) -> None:
    """Offline: every file (of ``files``, default all the entry's) that is neither cached nor in
    a local folder, named in one error."""
    missing = [f for f in (entry.files if files is None else files)
               if urlparse(f.url).scheme.lower() != "file" and not is_cached(entry, f, cache)]
    if missing:
        raise ZooError(f"{entry.label}: offline ({ENV_OFFLINE}=1) and not in the cache {model_cache(entry, cache)}: "
                       f"{', '.join(f.name for f in missing)} (from {missing[0].url}); download it once online "
                       f"(fcbv zoo download {entry.name} --model_version {entry.version}), or set {ENV_URL} to a folder that holds it")


def download(name: str, manifest: str | Path | None = None, cache: str | Path | None = None, progress: bool = False, *,
             version: str | None = None, base_url: str | None = None, offline: bool | None = None,
             only: tuple[str, ...] | list[str] | None = None) -> dict[str, Path]:
    """The entry's files in the cache (downloaded and verified if not there yet): ``{file name: path}``.

    Args:
        name: A model name of the zoo.
        manifest: Default: :func:`manifest_path`.
        cache: Default: :func:`cache_dir`.
        progress: Show a progress bar for HTTP downloads.
        version: Default: the newest.
        base_url: Where relative file URLs point (:func:`zoo_base_url`).
        offline: Fetch nothing over the network; default: ``$FCBV_OFFLINE``.
        only: These of the entry's file names only (default: every file).
    """
    import pooch

    entry = get_entry(name, manifest, version, base_url)
    files = entry.files
    if only is not None:
        unknown = sorted(set(only) - {f.name for f in entry.files})
        if unknown:
            raise ZooError(f"{entry.label}: no file {', '.join(unknown)} in the entry (files: {', '.join(f.name for f in entry.files)})")
        files = tuple(f for f in entry.files if f.name in only)
    if is_offline() if offline is None else offline:
        _check_offline(entry, cache, files)
    folder = model_cache(entry, cache)
    out = {}
    for f in files:
        downloader = _downloader(entry, f, cache, progress)
        try:
            path = pooch.retrieve(f.url, known_hash=f"sha256:{f.sha256}", fname=f.name, path=folder, downloader=downloader)
        except Exception as error:  # pooch's hash mismatch (ValueError, naming both hashes), network and file errors
            _remove_empty(folder, levels=2)
            if isinstance(error, ValueError):
                raise ZooError(f"{entry.name}/{f.name} (v{entry.version}): rejected, the download does not match the manifest ({error})") from None
            raise ZooError(f"{entry.name}/{f.name} (v{entry.version}): download from {f.url} failed ({error})") from None
        out[f.name] = Path(path)
    return out


def _remove_empty(folder: Path, levels: int) -> None:
    """Remove ``folder`` and up to ``levels - 1`` of its parents while they are empty folders."""
    for path in [folder, *folder.parents][:levels]:
        if not path.is_dir() or any(path.iterdir()):
            return
        path.rmdir()


def clear(name: str | None = None, version: str | None = None, cache: str | Path | None = None) -> tuple[list[Path], int]:
    """Remove cached zoo files: all of them, one name's (every version), or one version's, with
    their interrupted downloads. Only ``CACHE/models/`` and ``CACHE/downloads/`` are touched,
    never the manifest's own files. Returns the folders removed and the bytes freed."""
    if version is not None and name is None:
        raise ZooError("a version to clear needs the model's name")
    root = Path(cache) if cache is not None else cache_dir()
    parts = [path_component(p, what) for p, what in ((name, "model name"), (version, "version")) if p is not None]
    removed, freed = [], 0
    for top in ("models", "downloads"):
        target = root.joinpath(top, *parts)
        if target.is_symlink():
            target.unlink()
        elif target.is_dir():
            freed += sum(p.stat().st_size for p in target.rglob("*") if p.is_file() and not p.is_symlink())
            shutil.rmtree(target)
        else:
            continue
        removed.append(target)
        _remove_empty(target.parent, levels=len(parts) - 1)  # a name folder left empty goes too
    return removed, freed


def default_model(manifest: str | Path | None = None) -> str:
    """The manifest's ``default`` model name (what ``fcbv demo`` runs, at its newest version;
    ``fcbv zoo add`` sets it)."""
    path = Path(manifest) if manifest is not None else manifest_path()
    entries = read_manifest(path)
    name = _read_json(path).get("default")
    if name is None:  # the first FCBV-Net (a features entry is no policy to run)
        name = next((e.name for e in entries if e.kind == "fcbv"), None)
        if name is None:
            raise ZooError(f"{path}: the zoo lists no FCBV-Net models yet (fcbv zoo add puts one in)")
    return name


def onnx_folder(name: str, manifest: str | Path | None = None, cache: str | Path | None = None, *,
                version: str | None = None, base_url: str | None = None, offline: bool | None = None) -> Path:
    """The folder of a zoo model's ONNX export (downloaded and verified once), for
    :func:`fcbv.policy.onnx.onnx_policy`."""
    files = download(name, manifest, cache, version=version, base_url=base_url, offline=offline)
    missing = [f for f in ("scores.onnx", "pair_value.onnx", "policy.json") if f not in files]
    if missing:
        raise ZooError(f"{name}: the entry has no ONNX export (missing {', '.join(missing)})")
    return files["scores.onnx"].parent


def file_entry(path: str | Path, url: str | None = None) -> dict:
    """A manifest ``files`` item for a local file (its sha256 and size)."""
    from fcbv.io import sha256_of

    path = Path(path)
    return {"name": path.name, "url": url or path.name, "sha256": sha256_of(path), "size": path.stat().st_size}


#: ``fcbv fit --ckpt_path zoo:NAME`` (or ``zoo:NAME@VERSION``): resume from a zoo entry's training checkpoint.
CHECKPOINT_PREFIX = "zoo:"


def checkpoint_reference(value) -> tuple[str, str | None] | None:
    """``(name, version or None)`` of a ``zoo:NAME`` / ``zoo:NAME@VERSION`` checkpoint
    reference; ``None`` for anything else (a path, ``last``, ``best``)."""
    if not isinstance(value, str) or not value.startswith(CHECKPOINT_PREFIX):
        return None
    name, at, version = value[len(CHECKPOINT_PREFIX):].partition("@")
    if not name or (at and not version):
        raise ZooError(f"a zoo checkpoint is zoo:NAME or zoo:NAME@VERSION, got {value!r} (fcbv zoo list shows the names and versions)")
    return name, version or None


def export_file(entry: ModelEntry) -> ModelFile:
    """The F_feat export (``.pt``) of a ``features`` entry; a :class:`ZooError` naming the entry
    for another kind or an entry without one."""
    if entry.kind != "features":
        raise ZooError(f"{entry.label} is a {entry.kind!r} entry, not a 'features' one: it holds no F_feat export "
                       f"(fcbv zoo list shows each entry's kind)")
    name = entry.training.get("export") or next((f.name for f in entry.files if f.name.endswith(".pt")), None)
    match = next((f for f in entry.files if f.name == name), None)
    if match is None:
        raise ZooError(f"{entry.label}: no F_feat export (.pt) among {', '.join(f.name for f in entry.files)}")
    return match


def features_export(name: str, manifest: str | Path | None = None, cache: str | Path | None = None, *,
                    version: str | None = None, base_url: str | None = None,
                    offline: bool | None = None) -> tuple[ModelEntry, Path]:
    """The entry and the local path of a features entry's F_feat export, downloaded and verified
    once (the training checkpoint beside it is not fetched): what a ``features: zoo:NAME``
    setting of FCBV-Net or UGM-PolicyTransfer reads (:func:`resolve_features`)."""
    entry = get_entry(name, manifest, version, base_url)
    export = export_file(entry)
    files = download(entry.name, manifest, cache, version=entry.version, base_url=base_url, offline=offline, only=(export.name,))
    return entry, files[export.name]


def resolve_features(value: str | Path) -> Path:
    """The local F_feat export of a ``features`` setting: a file path as it is, a
    ``zoo:NAME`` / ``zoo:NAME@VERSION`` reference (:data:`CHECKPOINT_PREFIX`) downloaded and
    verified once into the cache (:func:`features_export`, the manifest and cache that
    ``$FCBV_ZOO_MANIFEST``, ``$FCBV_ZOO_URL``, ``$FCBV_HOME`` and ``$FCBV_OFFLINE`` name)."""
    reference = checkpoint_reference(str(value))
    return Path(value) if reference is None else features_export(reference[0], version=reference[1])[1]


def features_fingerprint(value: str | Path) -> dict:
    """What decides an F_feat setting, without downloading: ``{"path", "sha256"}`` of a file
    (``sha256`` ``None`` when it is missing), or for a ``zoo:`` reference the entry it resolves to
    now and its export's sha256 from the manifest, so a newer version of ``zoo:NAME`` is another
    fingerprint."""
    from fcbv.io import file_fingerprint

    reference = checkpoint_reference(str(value))
    if reference is None:
        return file_fingerprint(value)
    entry = get_entry(*reference)
    return {"path": f"{CHECKPOINT_PREFIX}{entry.name}@{entry.version}", "sha256": export_file(entry).sha256}


def training_checkpoint(name: str, version: str | None = None, manifest: str | Path | None = None, cache: str | Path | None = None, *,
                        model_class: str | None = None, base_url: str | None = None,
                        offline: bool | None = None) -> tuple[ModelEntry, Path]:
    """The entry and the local path of a features entry's resumable training checkpoint (the
    Lightning checkpoint ``fcbv zoo add-features`` shipped: weights, optimiser, scheduler, loop
    and callback states), downloaded and verified once; the rest of the entry is not fetched.

    Errors name what is wrong: an unknown name or version, an entry of another kind (an
    ``fcbv`` entry holds weights for inference only), a features entry without a training
    checkpoint, one of another LightningModule than ``model_class`` (the config's
    ``model.class_path``), a file missing from the entry or at its URL.
    """
    entry = get_entry(name, manifest, version, base_url)
    ref = f"{CHECKPOINT_PREFIX}{entry.name}@{entry.version}"
    if entry.kind != "features":
        raise ZooError(f"{ref} is a {entry.kind!r} entry, not a 'features' one: its checkpoint holds weights for inference, "
                       f"no optimiser or loop state to resume from; resume from a features entry shipped by fcbv zoo add-features")
    checkpoint = entry.training.get("checkpoint")
    if not checkpoint:
        raise ZooError(f"{ref}: this features entry holds no training checkpoint to resume from (files: "
                       f"{', '.join(f.name for f in entry.files)}); fcbv zoo add-features ships one")
    expected = entry.training.get("model_class")
    if model_class is not None and expected and model_class != expected:
        raise ZooError(f"{ref} resumes a {expected}, but the config trains a {model_class}")
    files = download(entry.name, manifest, cache, version=entry.version, base_url=base_url, offline=offline, only=(checkpoint,))
    return entry, files[checkpoint]
