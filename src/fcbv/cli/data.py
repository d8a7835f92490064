"""The dataset commands: ``fcbv collect``, ``fcbv data relabel``, ``fcbv data pools`` (resumable
jobs: Ctrl-C exits 130 saying what is stored and that the same command resumes) and ``fcbv data
info``."""

from __future__ import annotations

from jsonargparse import ArgumentParser, Namespace

from fcbv.cli.common import class_arguments, run_job, usage_errors, warnings_as_lines

collect_arguments = class_arguments("fcbv.data.collect", "CollectConfig", "collect", "Collection")
relabel_arguments = class_arguments("fcbv.data.collect", "RelabelConfig", "relabel", "Re-labelling")
pools_arguments = class_arguments("fcbv.data.pools", "PoolConfig", "pools", "Deformation-pool")


def run_collect(cfg: Namespace) -> int:
    """Collect; each repair of the folder is one warning line, and Ctrl-C (exit 130) says what
    is stored and that the same command resumes."""
    from fcbv.data.collect import collect, interrupted_message
    from fcbv.data.shards import ShardWarning

    config = cfg.collect
    with warnings_as_lines(ShardWarning):
        return run_job(config, collect, interrupted_message,
                       lambda writer: print(f"{config.out}: {writer.count} transitions in {len(writer.shards)} shards"))


def run_relabel(cfg: Namespace) -> int:
    """Re-label; Ctrl-C (exit 130) says what is stored and that the same command resumes."""
    from fcbv.data.collect import relabel, relabel_interrupted_message

    config = cfg.relabel
    return run_job(config, relabel, relabel_interrupted_message,
                   lambda writer: print(f"{config.out}: {writer.count} oracle re-labels of states from {config.source}"))


def run_pools(cfg: Namespace) -> int:
    """Build pools; Ctrl-C (exit 130) says what is stored and that the same command resumes."""
    from fcbv.data.pools import build_pools, interrupted_message

    config = cfg.pools
    return run_job(config, build_pools, interrupted_message,
                   lambda manifest: print(f"{config.out}: {len(manifest['garments'])} garments, {config.states} states each; "
                                          "visible front share by state: "
                                          + " ".join(f"{s:.2f}" for s in manifest["front_share"]["by_state"])))


def data_info_arguments(parser: ArgumentParser) -> None:
    from fcbv.data.labels import CLASS_REWARD_THRESHOLD

    parser.add_argument("path", type=str, help="A dataset folder written by fcbv collect")
    parser.add_argument("--class_reward_threshold", type=float, default=CLASS_REWARD_THRESHOLD,
                        help="r_c: count labels with reward above it (and annotated Done) as the class loss uses them (paper: 0.3)")


def run_data_info(cfg: Namespace) -> int:
    """Print a dataset's counts per primitive and source, reward histogram and garments."""
    from fcbv.data.info import dataset_summary, format_summary
    from fcbv.data.shards import ShardError

    with usage_errors(ShardError):
        summary = dataset_summary(cfg.path, cfg.class_reward_threshold)
    print(format_summary(summary))
    return 0
