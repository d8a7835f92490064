"""Training: the LightningCLI subcommands (``fcbv fit``, ``validate``, ``test``, ``predict``;
:mod:`fcbv.trainer`) and the pre-trained features, ``fcbv features export`` and ``fcbv features
eval``."""

from __future__ import annotations

from jsonargparse import ArgumentParser, Namespace

from fcbv.cli.common import check_device, class_arguments, usage_errors

#: Subcommands that LightningCLI owns (fcbv.trainer).
LIGHTNING_SUBCOMMANDS = ("fit", "validate", "test", "predict")


def run_lightning(args: list[str]) -> int:
    """A LightningCLI subcommand with its own arguments (``args[0]`` one of
    :data:`LIGHTNING_SUBCOMMANDS`)."""
    from fcbv.trainer import run

    return run(args)


features_eval_arguments = class_arguments("fcbv.eval.correspondence", "CorrespondenceConfig", "features", "Evaluation")


def run_features_eval(cfg: Namespace) -> int:
    """Correspondence accuracy of F_feat on a deformation pool: the table, and where its files went."""
    from fcbv.eval.correspondence import evaluate_correspondence

    check_device(cfg.features.device)
    with usage_errors(FileNotFoundError, ValueError):
        results = evaluate_correspondence(cfg.features)
    print(results["table"], end="")
    print(f"-> {cfg.features.out}/table.md, results.json, features-pca.png")
    return 0


def features_export_arguments(parser: ArgumentParser) -> None:
    parser.add_argument("--ckpt", type=str, required=True,
                        help="A FeaturePretrainer checkpoint (.ckpt) written by fcbv fit, or an FCBVNet one (its frozen F_feat)")
    parser.add_argument("--out", type=str, required=True, help="Where to write F_feat alone (.pt)")


def run_features_export(cfg: Namespace) -> int:
    """F_feat alone, from a pre-training checkpoint or from the FCBV-Net checkpoint that froze it
    (so another model, or the UGM baseline, can use the very features a shipped model was
    trained with)."""
    from fcbv.models.features import export_features, load_frozen_features, load_pretrainer, read_lightning_checkpoint

    with usage_errors(FileNotFoundError, ValueError):
        hparams, _ = read_lightning_checkpoint(cfg.ckpt, "FeaturePretrainer or FCBVNet")
        if "net" in hparams:  # an FCBVNet: the frozen F_feat inside it
            from fcbv.models.fcbv_net import FCBVNet

            if hparams.get("input_features", "f_feat") == "xyz":
                raise ValueError(f"{cfg.ckpt}: this FCBVNet takes xyz input and holds no F_feat")
            source = FCBVNet.load_checkpoint(cfg.ckpt).features.extractor
        else:
            source = load_pretrainer(cfg.ckpt)
        path = export_features(source, cfg.out)
        frozen = load_frozen_features(path)
    print(f"{path}: F_feat, D = {frozen.dim}, {sum(p.numel() for p in frozen.parameters()):,} parameters, frozen on load")
    return 0
