"""The model zoo's commands: ``fcbv zoo list``, ``download``, ``clear``, ``add`` and
``add-features`` (:mod:`fcbv.zoo`)."""

from __future__ import annotations

from pathlib import Path

from jsonargparse import ArgumentParser, Namespace

from fcbv.cli.common import model_version_argument, usage_errors


def zoo_list_arguments(parser: ArgumentParser) -> None:
    parser.add_argument("--manifest", type=str | None, default=None,
                        help="A zoo manifest (default: checkpoints/manifest.json or $FCBV_ZOO_MANIFEST)")
    parser.add_argument("--base_url", type=str | None, default=None,
                        help="Where the manifest's relative file URLs point: an https:// address or a folder "
                             "(default: $FCBV_ZOO_URL, else the manifest's base_url, else its folder)")


def run_zoo_list(cfg: Namespace) -> int:
    """Every model and version of the manifest, with its size, metrics and marks (default, cached)."""
    from fcbv.zoo import ZooError, base_url, cache_dir, default_model, is_cached, is_offline, list_models, manifest_path

    with usage_errors(ZooError):
        entries = list_models(cfg.manifest, cfg.base_url)
        default = default_model(cfg.manifest) if any(e.kind == "fcbv" for e in entries) else None
        source, offline = base_url(cfg.manifest, cfg.base_url), is_offline()
    print(f"zoo {cfg.manifest or manifest_path()}: files from {source}, cached in {cache_dir()}"
          + ("; offline (FCBV_OFFLINE): cached and local files only" if offline else ""))
    if not entries:
        print("the zoo lists no models yet")
    shown = set()  # names listed already: entries come newest version first
    for e in entries:
        size = sum(f.size for f in e.files) / 1e6
        metrics = ", ".join(f"{k} {v}" for k, v in e.metrics.items())
        marks = []
        if e.name == default and e.name not in shown:
            marks.append("default")  # what fcbv demo runs: the default name's newest version
        if all(is_cached(e, f, verify=False) for f in e.files):
            marks.append("cached")
        shown.add(e.name)
        mark = f"  ({', '.join(marks)})" if marks else ""
        print(f"{e.name}  v{e.version}{mark}  {size:.1f} MB  {e.description}" + (f"  [{metrics}]" if metrics else ""))
    return 0


def zoo_download_arguments(parser: ArgumentParser) -> None:
    parser.add_argument("name", type=str, help="A model name from fcbv zoo list")
    model_version_argument(parser, "The version to download (default: the newest; fcbv zoo list shows them)")
    zoo_list_arguments(parser)


def run_zoo_download(cfg: Namespace) -> int:
    """Download a model's files into the cache, each verified by its sha256."""
    from fcbv.zoo import ZooError, download

    with usage_errors(ZooError):
        files = download(cfg.name, cfg.manifest, progress=True, version=cfg.model_version, base_url=cfg.base_url)
    for name, path in files.items():
        print(f"{name}: {path} (sha256 verified)")
    return 0


def zoo_clear_arguments(parser: ArgumentParser) -> None:
    parser.add_argument("name", type=str | None, nargs="?", default=None, help="A model name (default: every model)")
    model_version_argument(parser, "Only this version of NAME (default: all its versions)")


def run_zoo_clear(cfg: Namespace) -> int:
    """Remove cached models (all, one name, or one version) and say what was freed."""
    from fcbv.zoo import ZooError, cache_dir, clear

    with usage_errors(ZooError):
        removed, freed = clear(cfg.name, cfg.model_version)
    what = cfg.name if cfg.model_version is None else f"{cfg.name} v{cfg.model_version}"
    if not removed:
        print(f"nothing cached for {what or 'the zoo'} in {cache_dir()}")
    for path in removed:
        print(f"removed {path}")
    if removed:
        print(f"{freed / 1e6:.1f} MB freed")
    return 0


def zoo_add_arguments(parser: ArgumentParser) -> None:
    parser.add_argument("--ckpt", type=str, required=True, help="The FCBV-Net checkpoint (.ckpt) to ship")
    parser.add_argument("--name", type=str, required=True, help="Zoo name (lower-case, e.g. fcbv-cpu)")
    parser.add_argument("--config", type=str, required=True, help="The config that trained it (copied as config.yaml)")
    parser.add_argument("--metrics", type=str | None, default=None, help="results.json of fcbv evaluate with a method that ran this checkpoint")
    parser.add_argument("--method", type=str | None, default=None, help="That method's name, if the checkpoint's file name does not identify it")
    parser.add_argument("--num_points", type=int | None, default=None, help="N of the ONNX graphs (default: the evaluated method's selection.num_points)")
    model_version_argument(parser, "The version to write (default: the newest numbered version + 1; 1 for a new name); "
                                   "earlier versions are kept")
    parser.add_argument("--description", type=str, default="", help="One line for fcbv zoo list")
    parser.add_argument("--features", type=str | None, default=None, help="An F_feat export to ship beside it (the checkpoint already holds F_feat)")
    parser.add_argument("--default", type=bool | None, default=None, help="Make it the default model (fcbv demo); default: if the zoo has none")
    zoo_list_arguments(parser)


def run_zoo_add(cfg: Namespace) -> int:
    """Ship a model, then log its zoo folder to W&B as a model artifact named after it, with the
    manifest entry (version, metrics, evaluation, selection) in its metadata."""
    from fcbv.policy.export import log_export
    from fcbv.zoo import ZooError, manifest_path
    from fcbv.zoo.ship import add_model

    with usage_errors(ZooError, FileNotFoundError, ValueError):
        entry = add_model(cfg.ckpt, cfg.name, cfg.config, cfg.metrics, method=cfg.method, num_points=cfg.num_points, version=cfg.model_version,
                          description=cfg.description, features=cfg.features, manifest=cfg.manifest, default=cfg.default)
    size = sum(f["size"] for f in entry["files"]) / 1e6
    print(f"{entry['name']} v{entry['version']}: {len(entry['files'])} files, {size:.1f} MB -> "
          f"{', '.join(f['url'] for f in entry['files'])}; manifest updated")
    folder = Path(cfg.manifest or manifest_path()).parent / entry["name"] / entry["version"]
    log_export(folder, cfg.ckpt, name=entry["name"], job_type="zoo-add",
               metadata={"zoo": {k: v for k, v in entry.items() if k != "files"}})
    return 0


def zoo_add_features_arguments(parser: ArgumentParser) -> None:
    parser.add_argument("--ckpt", type=str, required=True,
                        help="The F_feat pre-training checkpoint written by fcbv fit (last.ckpt), shipped whole so that a run resumes from it")
    parser.add_argument("--name", type=str, required=True, help="Zoo name (lower-case, e.g. f-feat-tops)")
    parser.add_argument("--config", type=str, required=True, help="The config that trained it (copied as config.yaml)")
    model_version_argument(parser, "The version to write (default: the newest numbered version + 1; 1 for a new name); "
                                   "earlier versions are kept")
    parser.add_argument("--description", type=str, default="", help="One line for fcbv zoo list")
    parser.add_argument("--if_improved", type=bool, default=False,
                        help="Ship only if its val/loss is below the newest version's (else nothing is written, exit 0)")
    zoo_list_arguments(parser)


def run_zoo_add_features(cfg: Namespace) -> int:
    """Ship an F_feat training checkpoint as a features entry (F_feat export + the resumable
    checkpoint), then log its folder to W&B as a model artifact named after it."""
    from fcbv.wandb_run import artifact_name, log_run
    from fcbv.zoo import ZooError, manifest_path
    from fcbv.zoo.ship import NotImproved, add_features

    with usage_errors(ZooError):
        try:
            entry = add_features(cfg.ckpt, cfg.name, cfg.config, version=cfg.model_version, description=cfg.description,
                                 manifest=cfg.manifest, if_improved=cfg.if_improved)
        except NotImproved as error:  # nothing to ship: not a fault
            print(f"{cfg.name}: {error}")
            return 0
    sizes = {f["name"]: f["size"] for f in entry["files"]}
    training = entry["training"]
    print(f"{entry['name']} v{entry['version']}: {len(entry['files'])} files, {sum(sizes.values()) / 1e6:.2f} MB "
          f"({training['checkpoint']} {sizes[training['checkpoint']] / 1e6:.2f} MB to resume from, "
          f"{training['export']} {sizes[training['export']] / 1e6:.2f} MB frozen F_feat) at epoch {training['epoch']}, "
          f"step {training['global_step']}; manifest updated. Resume: fcbv fit --config ... --ckpt_path zoo:{entry['name']}@{entry['version']}")
    folder = Path(cfg.manifest or manifest_path()).parent / entry["name"] / entry["version"]

    def log(wandb, run) -> None:
        metadata = {"zoo": {k: v for k, v in entry.items() if k != "files"}}
        run.config.update(metadata)
        artifact = wandb.Artifact(artifact_name(entry["name"]), type="model", metadata=metadata)
        artifact.add_dir(str(folder))
        run.log_artifact(artifact)

    log_run(f"zoo add-features {folder}", log, name=entry["name"], group="zoo-add", job_type="zoo-add")
    return 0
