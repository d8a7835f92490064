"""The ``fcbv`` command line.

``main()`` is a dispatcher: LightningCLI subcommands (``fit``, ``validate``, ``test``,
``predict``; :mod:`fcbv.trainer`) are routed before jsonargparse sees the arguments; every
other subcommand is an entry of :data:`SUBCOMMANDS` (a space in its name makes a group:
``"sim show"`` is ``fcbv sim show``) with a function that adds its arguments to its own
jsonargparse parser and a handler that gets the instantiated namespace. The handlers live in
one module per concept: :mod:`~fcbv.cli.demo`, :mod:`~fcbv.cli.sim_show`, :mod:`~fcbv.cli.data`
(collect, relabel, pools, info), :mod:`~fcbv.cli.train` (LightningCLI, features),
:mod:`~fcbv.cli.evaluate`, :mod:`~fcbv.cli.export`, :mod:`~fcbv.cli.zoo` and
:mod:`~fcbv.cli.infer`; what they share is :mod:`~fcbv.cli.common`. Each imports its library
inside the handler, so ``fcbv --help`` stays fast and ``fcbv demo`` never imports torch.

Simulator settings: ``--config FILE`` loads a :class:`~fcbv.sim.env.SimConfig` YAML whose
top-level keys are its sections (``garments``, ``cloth``, ``camera``, ``coverage``,
``primitives``, ``crumple``; ``configs/sim/default.yaml`` lists every field), and dotted flags
override single fields, later flags winning: ``--sim.cloth.substeps 8``.

Exit codes: 0 success, 1 the simulation itself failed, 2 bad input (arguments, config, garment
id, mesh file, output folder), with one ``fcbv: error: ...`` line on stderr and no traceback.
"""

from __future__ import annotations

import sys
from argparse import ArgumentError
from dataclasses import dataclass
from typing import Callable, Sequence

from jsonargparse import ArgumentParser, Namespace

from fcbv.cli.common import UsageError
from fcbv.cli.data import (collect_arguments, data_info_arguments, pools_arguments, relabel_arguments, run_collect,
                           run_data_info, run_pools, run_relabel)
from fcbv.cli.demo import DEMO_CONFIG, DEMO_POLICIES, demo_arguments, run_demo
from fcbv.cli.evaluate import evaluate_arguments, run_evaluate
from fcbv.cli.export import export_arguments, run_export
from fcbv.cli.infer import INFER_SCHEMA, infer_arguments, run_infer
from fcbv.cli.sim_show import ACTIONS, run_sim_show, sim_show_arguments
from fcbv.cli.train import (LIGHTNING_SUBCOMMANDS, features_eval_arguments, features_export_arguments, run_features_eval,
                            run_features_export, run_lightning)
from fcbv.cli.zoo import (run_zoo_add, run_zoo_add_features, run_zoo_clear, run_zoo_download, run_zoo_list, zoo_add_arguments,
                          zoo_add_features_arguments, zoo_clear_arguments, zoo_download_arguments, zoo_list_arguments)
from fcbv.io import one_line

__all__ = ["ACTIONS", "DEMO_CONFIG", "DEMO_POLICIES", "INFER_SCHEMA", "LIGHTNING_SUBCOMMANDS", "SUBCOMMANDS", "TRAIN_MODULES",
           "Subcommand", "UsageError", "build_parser", "main", "missing_extra_message", "parse_subcommand", "usage"]


@dataclass(frozen=True)
class Subcommand:
    """One ``fcbv`` subcommand: its help line, the function that adds its arguments, and its
    handler (the instantiated namespace in, the exit code out)."""

    help: str
    add_arguments: Callable[[ArgumentParser], None]
    run: Callable[[Namespace], int]
    config_group: str | None = "sim"  # the dataclass group that --config FILE loads (None: --config is the subcommand's own)
    default_config: str | None = None  # a config of that group loaded first unless one is given (found by fcbv.config.find_config)


SUBCOMMANDS: dict[str, Subcommand] = {
    "demo": Subcommand("Crumple an unseen garment and smooth it with the zoo's FCBV-Net on ONNX Runtime (or --policy scripted)", demo_arguments, run_demo,
                       default_config=DEMO_CONFIG),
    "sim show": Subcommand("Render flat, crumpled and after-one-action images side by side", sim_show_arguments, run_sim_show),
    "collect": Subcommand("Run a policy in batched environments and record transitions as shards", collect_arguments, run_collect, "collect"),
    "data relabel": Subcommand("Oracle re-labels of a share of a self-supervised dataset's states", relabel_arguments, run_relabel, "relabel"),
    "data pools": Subcommand("Simulate and store deformation pools (states per garment) for feature pre-training", pools_arguments, run_pools, "pools"),
    "evaluate": Subcommand("Steps80, FinalCovH5 and Drop80 of several methods on seen and unseen garments, with the coverage figure", evaluate_arguments, run_evaluate, "evaluate"),
    "export": Subcommand("ONNX graphs of an FCBV-Net checkpoint for torch-free inference", export_arguments, run_export),
    "infer": Subcommand("The action for a point cloud or a depth camera's image from an ONNX export or zoo model, as JSON", infer_arguments, run_infer),
    "zoo list": Subcommand("Pretrained models of the zoo, every version, with their metrics and what is cached", zoo_list_arguments,
                           run_zoo_list),
    "zoo add": Subcommand("Export a checkpoint and register it in the zoo manifest with its config and evaluated metrics", zoo_add_arguments, run_zoo_add, None),
    "zoo add-features": Subcommand("Ship an F_feat pre-training checkpoint (resumable with fcbv fit --ckpt_path zoo:NAME) and its frozen export as a features entry",
                                   zoo_add_features_arguments, run_zoo_add_features, None),
    "zoo download": Subcommand("Download a zoo model (newest version, or --model_version) into the cache, verified by sha256",
                               zoo_download_arguments, run_zoo_download),
    "zoo clear": Subcommand("Remove downloaded zoo models from the cache (all, one name, or one --model_version)", zoo_clear_arguments,
                            run_zoo_clear, None),
    "features export": Subcommand("Write F_feat alone from a pre-training checkpoint, to be loaded frozen", features_export_arguments, run_features_export),
    "features eval": Subcommand("Correspondence accuracy of F_feat on a deformation pool, against references, and the PCA figure", features_eval_arguments, run_features_eval, "features"),
    "data info": Subcommand("Counts per primitive and source, reward histogram, garments covered", data_info_arguments, run_data_info),
}


# ---------------------------------------------------------------------------- dispatcher
def build_parser(name: str) -> ArgumentParser:
    """The jsonargparse parser of subcommand ``name`` (a key of :data:`SUBCOMMANDS`).

    Each subcommand gets its own parser rather than one parser with nested jsonargparse
    subcommands: jsonargparse 4.54 turns an unknown key inside a nested subcommand's config file
    into a bare ``KeyError: 'sim'`` instead of naming the key.
    """
    sub = SUBCOMMANDS[name]
    parser = ArgumentParser(
        prog=f"fcbv {name}",
        description=sub.help + (". --config FILE loads a SimConfig YAML (same as --sim FILE); dotted "
                                "flags such as --sim.cloth.substeps 8 override single fields, later flags winning."
                                if sub.config_group is not None else "."),
        exit_on_error=False,
    )
    sub.add_arguments(parser)
    return parser


def parse_subcommand(name: str, args: Sequence[str]) -> Namespace:
    """Subcommand ``name``'s settings from its flags (``--config FILE`` included), dataclasses
    instantiated, so their range checks have run."""
    parser = build_parser(name)
    cfg = parser.parse_args(_rewrite_config_flags(name, list(args)))
    instantiate = getattr(parser, "instantiate", None) or parser.instantiate_classes
    return instantiate(cfg)


def _split_command(args: list[str]) -> tuple[str | None, list[str]]:
    """The longest leading words of ``args`` that name a subcommand, and the rest."""
    for n in range(min(len(args), max(len(k.split()) for k in SUBCOMMANDS)), 0, -1):
        name = " ".join(args[:n])
        if name in SUBCOMMANDS:
            return name, args[n:]
    return None, args


def usage(prefix: str = "") -> str:
    """The subcommands (those of group ``prefix``, if given), one line each with its help."""
    names = [n for n in SUBCOMMANDS if n.startswith(prefix)]
    width = max(len(n) for n in names)
    lines = [f"usage: fcbv {prefix + ' ' if prefix else ''}SUBCOMMAND [options]   (fcbv SUBCOMMAND --help for its options)",
             "", "subcommands:"]
    lines += [f"  {n:<{width}}  {SUBCOMMANDS[n].help}" for n in names]
    if not prefix:
        lines.append(f"  {'/'.join(LIGHTNING_SUBCOMMANDS)}  LightningCLI training and evaluation (fcbv fit --config configs/<x>.yaml)")
    return "\n".join(lines)


def _rewrite_config_flags(name: str, args: list[str]) -> list[str]:
    """``--config FILE`` is an alias of ``--<group> FILE`` (the config loader of the subcommand's
    dataclass group, ``--sim`` for most); a subcommand with a ``default_config`` (the demo:
    ``configs/sim/demo.yaml``) gets ``--<group> FILE`` first unless a config is given."""
    sub = SUBCOMMANDS[name]
    group = sub.config_group
    if group is None:
        return list(args)
    out = []
    for arg in args:
        if arg == "--config":
            out.append(f"--{group}")
        elif arg.startswith("--config="):
            out.append(f"--{group}=" + arg.split("=", 1)[1])
        else:
            out.append(arg)
    if sub.default_config is not None and not any(a == f"--{group}" or a.startswith(f"--{group}=") for a in out):
        from fcbv.config import find_config

        found = find_config(sub.default_config)
        if found is None:
            print(f"fcbv: warning: {sub.default_config} not found; using the full-resolution SimConfig defaults "
                  "(slow on CPU)", file=sys.stderr)
        else:
            out[0:0] = [f"--{group}", str(found)]
    return out


#: Top-level modules of the ``train`` extra (pyproject.toml): the default install runs the
#: simulator, the demo and the ONNX Runtime policy without them.
TRAIN_MODULES = ("torch", "lightning", "torch_geometric", "torchvision", "wandb", "onnxscript")


def missing_extra_message(error: ImportError, command: str) -> str | None:
    """The one line telling how to install what ``command`` lacks, when ``error`` is a missing
    module of the ``train`` extra; else ``None``."""
    root = (error.name or "").split(".")[0]
    if root not in TRAIN_MODULES:
        return None
    return f"fcbv: error: `{command}` needs {root}, one of the training extras: pip install 'fcbv[train]'"


def main(args: Sequence[str] | None = None) -> int:
    """Run the ``fcbv`` command line with ``args`` (default ``sys.argv[1:]``); returns the exit code.
    A command that needs the ``train`` extra in an install without it is one line and exit 2."""
    args = list(sys.argv[1:] if args is None else args)
    try:
        return _main(args)
    except ImportError as error:
        name, _ = _split_command(args)
        message = missing_extra_message(error, f"fcbv {name or (args[0] if args else '')}")
        if message is None:
            raise
        print(message, file=sys.stderr)
        return 2


def _main(args: list[str]) -> int:
    if args[:1] in (["--version"], ["-V"]):
        from fcbv import __version__

        print(f"fcbv {__version__}")
        return 0
    if args and args[0] in LIGHTNING_SUBCOMMANDS:
        return run_lightning(args)
    from fcbv.sim.cloth import SimulationError
    from fcbv.sim.garments import GarmentError

    import warp as wp

    # the CLI reports progress itself; Warp's per-module "load ... (compiled)" lines are noise here
    wp.config.log_level = getattr(wp, "LOG_WARNING", 30)
    if not args or args[0] in ("-h", "--help"):
        print(usage())
        return 0 if args else 2
    name, rest = _split_command(args)
    if name is None:
        group = [n for n in SUBCOMMANDS if n.split()[0] == args[0]]
        if group and (len(args) == 1 or args[1] in ("-h", "--help")):
            print(usage(args[0]))
            return 0 if len(args) > 1 else 2
        print(f"fcbv: error: unknown subcommand {' '.join(args[:2] if group else args[:1])!r}; "
              f"expected one of: {', '.join(list(SUBCOMMANDS) + list(LIGHTNING_SUBCOMMANDS))}", file=sys.stderr)
        return 2
    subcommand = SUBCOMMANDS[name]
    try:
        sub_cfg = parse_subcommand(name, rest)
    except SystemExit as exit_:  # --help (0), or an argparse error that still exits (2)
        return exit_.code if isinstance(exit_.code, int) else 0 if exit_.code is None else 2
    except (ArgumentError, ValueError, TypeError) as error:  # unknown key, wrong type, bad value
        print(f"fcbv: error: {one_line(error)}", file=sys.stderr)
        return 2
    try:
        return subcommand.run(sub_cfg)
    except SimulationError as error:
        print(f"fcbv: simulation failed: {one_line(error)}", file=sys.stderr)
        return 1
    except (UsageError, GarmentError, OSError) as error:
        print(f"fcbv: error: {one_line(error)}", file=sys.stderr)
        return 2
