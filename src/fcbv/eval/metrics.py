"""The paper's smoothing metrics on coverage trajectories.

A trajectory is the coverage before the first action and after each of up to ``max_actions``
actions; a trial that stopped early (Done) keeps its last coverage for the remaining steps.

- Steps80: actions until coverage first reaches 0.80; a trial that never does counts as
  ``max_actions + 1`` (the number of such trials is reported beside it).
- FinalCovH5: coverage after exactly 5 actions (the last coverage if the trial stopped earlier).
- Drop80: ``(Steps80_unseen - Steps80_seen) / Steps80_seen``.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np


def pad_trajectory(coverage: Sequence[float], max_actions: int) -> np.ndarray:
    """``(max_actions + 1,)``: the coverages, the last one repeated after an early stop."""
    c = np.asarray(coverage, dtype=np.float64)
    if len(c) < 1 or len(c) > max_actions + 1:
        raise ValueError(f"a trajectory holds 1 to {max_actions + 1} coverages, got {len(c)}")
    return np.concatenate([c, np.full(max_actions + 1 - len(c), c[-1])])


def steps_to(trajectories: np.ndarray, threshold: float = 0.8) -> tuple[np.ndarray, np.ndarray]:
    """Per trial the actions until coverage >= threshold (0 if it starts there), and whether it
    ever got there; never-reaching trials count ``max_actions + 1``. ``trajectories`` ``(T, A + 1)``."""
    reached = trajectories >= threshold
    ever = reached.any(axis=1)
    first = np.where(ever, reached.argmax(axis=1), trajectories.shape[1])
    return first.astype(np.float64), ever


def coverage_after(trajectories: np.ndarray, actions: int = 5) -> np.ndarray:
    """Coverage after exactly ``actions`` actions (padded trajectories keep the last value)."""
    return trajectories[:, min(actions, trajectories.shape[1] - 1)]


def stopped_at(trajectories: np.ndarray, threshold: float = 0.8) -> np.ndarray:
    """The trajectories ``(T, A + 1)`` as they would read had each trial said Done at its first
    coverage ``>= threshold``: that coverage held to the end (unchanged for a trial that never
    gets there). Its FinalCovH5 against the real one says what a perfect Done decision at the
    threshold would be worth, and what acting on past it cost or gained."""
    steps, _ = steps_to(trajectories, threshold)  # a trial that never gets there: A + 1, past every column
    held = np.minimum(np.arange(trajectories.shape[1])[None, :], steps[:, None]).astype(np.int64)
    return np.take_along_axis(trajectories, held, axis=1)


def mean_ci95(values: np.ndarray) -> tuple[float, float]:
    """Mean and the half-width of its 95 % confidence interval (Student t)."""
    from scipy import stats

    v = np.asarray(values, dtype=np.float64)
    if len(v) < 2:
        return float(v.mean()), float("nan")
    return float(v.mean()), float(stats.t.ppf(0.975, len(v) - 1) * v.std(ddof=1) / np.sqrt(len(v)))


def drop80(steps_seen: float, steps_unseen: float) -> float:
    return (steps_unseen - steps_seen) / steps_seen


def summarise(trajectories: np.ndarray, threshold: float = 0.8, final_actions: int = 5) -> dict:
    """Steps80 (mean, CI, trials never reaching), FinalCovH5 (mean, CI) and the per-action
    mean and std of coverage."""
    steps, ever = steps_to(trajectories, threshold)
    final = coverage_after(trajectories, final_actions)
    s_mean, s_ci = mean_ci95(steps)
    f_mean, f_ci = mean_ci95(final)
    return {
        "trials": int(len(trajectories)),
        "steps80": s_mean, "steps80_ci95": s_ci, "never_reached_80": int((~ever).sum()),
        "final_cov_h5": f_mean, "final_cov_h5_ci95": f_ci,
        "coverage_mean": trajectories.mean(axis=0).tolist(), "coverage_std": trajectories.std(axis=0).tolist(),
    }


def paired_difference(values: np.ndarray, reference: np.ndarray) -> dict:
    """A method against a reference on the same starts: the per-trial differences ``values -
    reference`` ``(T,)``, their mean with its 95 % confidence half-width, the paired t statistic
    (mean / standard error; ``inf`` when every difference is equal and non-zero, 0 when all are
    zero) and how many trials came out above, equal to and below the reference."""
    d = np.asarray(values, dtype=np.float64) - np.asarray(reference, dtype=np.float64)
    if d.ndim != 1 or len(d) < 2:
        raise ValueError(f"a paired difference needs two equal-length trial lists of at least 2, got {np.shape(d)}")
    mean, ci = mean_ci95(d)
    sd = d.std(ddof=1)
    t = mean / (sd / np.sqrt(len(d))) if sd > 0 else (0.0 if mean == 0 else float(np.sign(mean) * np.inf))
    return {"mean": mean, "ci95": ci, "t": float(t), "above": int((d > 0).sum()), "equal": int((d == 0).sum()),
            "below": int((d < 0).sum()), "trials": int(len(d))}


def paired_comparison(trajectories: np.ndarray, reference: np.ndarray, threshold: float = 0.8, final_actions: int = 5) -> dict:
    """FinalCovH5 and Steps80 of padded trajectories ``(T, A + 1)`` against a reference's on the
    identical starts (row ``k`` of both is trial ``k``): :func:`paired_difference` of each."""
    if trajectories.shape != reference.shape:
        raise ValueError(f"paired trials must match: {trajectories.shape} vs {reference.shape}")
    steps, _ = steps_to(trajectories, threshold)
    steps_ref, _ = steps_to(reference, threshold)
    return {"final_cov_h5": paired_difference(coverage_after(trajectories, final_actions), coverage_after(reference, final_actions)),
            "steps80": paired_difference(steps, steps_ref)}
