"""``fcbv evaluate``: Steps80, FinalCovH5 and Drop80 of several methods on seen and unseen
garments (:mod:`fcbv.eval.evaluate`)."""

from __future__ import annotations

from jsonargparse import Namespace

from fcbv.cli.common import class_arguments, run_job

evaluate_arguments = class_arguments("fcbv.eval.evaluate", "EvalConfig", "evaluate", "Evaluation")


def run_evaluate(cfg: Namespace) -> int:
    """Evaluate, then log the results to W&B (offline unless ``WANDB_MODE`` says otherwise);
    Ctrl-C (exit 130) says which methods are kept and that the same command resumes."""
    from fcbv.eval.evaluate import RESULT_FILES, evaluate, interrupted_message, log_evaluation

    def report(results: dict) -> None:
        print(results["table"], end="")
        print(f"-> {cfg.evaluate.out}/{', '.join(RESULT_FILES)}")
        log_evaluation(results, cfg.evaluate)

    return run_job(cfg.evaluate, evaluate, interrupted_message, report)
