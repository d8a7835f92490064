"""Why a policy wins or loses: what it did, action by action, and a summary per condition.

Every action a rollout executes leaves a record (:func:`action_record`): the primitive, its
pixels, the 3D points the environment ray-cast them to, the particles each gripper held, and
the coverage before and after. :func:`summarise_actions` pools the records of a condition's
trials into, per primitive:

- ``count``, ``share``: how often the policy chose it (Done included), of all its actions.
- ``grasp_width`` (Fling, Drag): metres between the two 3D grasp points ``p1`` and ``p2``;
  ``mean``, ``median`` and ``q10`` (the 10 % quantile: the narrow grasps).
- ``pick_to_place`` (PickPlace): metres in the table plane from the pick point to the place
  point, the distance the grasped cloth is carried (not a width).
- ``grippers``, ``empty_grippers``, ``empty_rate``: grippers meant to grasp (two per Fling or
  Drag, one per PickPlace) and how many of them held no particle; ``missed_actions``: actions
  with such a gripper, which the environment turns into no-ops.
- ``dcov_mean``: mean coverage change of its actions (after minus before).

:func:`coverage_bands` splits the same records by the coverage before each action
(:data:`fcbv.data.info.COVERAGE_BANDS`): what a policy does, and what it gains, on a crumpled, a half-smoothed
and a nearly flat garment; :func:`fling_widths` splits the Flings by grasp width;
:func:`stopping_at_threshold` compares FinalCovH5 with what a Done at the first coverage at or
above the threshold would have kept, and says how episodes end: the coverage after the last
action (Done or the budget), how many end at or above the threshold and how many reached it
and lost it again; :func:`trial_styles` names each trial's garment style, and the last table
gives FinalCovH and end coverage per style. ``diagnostics.md`` holds the five tables; ``python -m
fcbv.eval.diagnostics RESULTS_JSON`` writes it again from a run's ``results.json``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from fcbv.data.info import band_cell, band_label, coverage_bands
from fcbv.eval.metrics import coverage_after, pad_trajectory, paired_difference, stopped_at
from fcbv.io import atomic_write_bytes
from fcbv.vocabulary import PRIMITIVE_NAMES, Primitive

#: Grippers each primitive closes on the cloth (PickPlace picks with the first arm only).
GRIPPERS = {Primitive.FLING: 2, Primitive.DRAG: 2, Primitive.PICK_PLACE: 1, Primitive.DONE: 0}
LOW_QUANTILE = 0.1  # the "q10" of grasp widths and pick-to-place distances
#: Edges (metres) of the fling grasp-width bins of :func:`fling_widths`; our choice: 0.15 m is the
#: policies' narrowest allowed fling, 0.45 m about the oracle's median (its shoulders).
FLING_WIDTH_BINS: tuple[float, ...] = (0.30, 0.45, 0.60)


def action_record(info: dict, coverage_after: float) -> dict:
    """One executed action as the log keeps it, from ``GarmentEnv.step``'s ``info`` and the
    coverage after it: ``primitive``, pixels ``p1``/``p2`` ``(2,)``, ``grasp_points`` ``(2, 3)``
    and ``place_point`` ``(3,)`` in metres, ``grasp_hit`` and ``grasped`` ``(2,)``,
    ``coverage_before``, ``coverage_after`` and ``dcov``. A Done record's points and counts
    are unused; a PickPlace's second grasp point is unused (it places at ``place_point``)."""
    action, before = info["action"], float(info["coverage_before"])
    return {
        "primitive": Primitive.parse(action["primitive"]).value, "p1": list(action["p1"]), "p2": list(action["p2"]),
        "grasp_points": info["grasp_points"], "place_point": info["place_point"],
        "grasp_hit": info["grasp_hit"], "grasped": info["grasped"],
        "coverage_before": before, "coverage_after": float(coverage_after), "dcov": float(coverage_after) - before,
    }


def grasp_width(record: dict) -> float:
    """Metres between the two 3D grasp points of a Fling or Drag record."""
    p = np.asarray(record["grasp_points"], dtype=np.float64)
    return float(np.linalg.norm(p[0] - p[1]))


def pick_to_place(record: dict) -> float:
    """Metres in the table plane from a PickPlace record's pick point to its place point."""
    pick, place = (np.asarray(record[k], dtype=np.float64) for k in ("grasp_points", "place_point"))
    return float(np.linalg.norm(pick[0, :2] - place[:2]))


def empty_grippers(record: dict) -> np.ndarray:
    """``(grippers,)`` bool: which of the grippers meant to grasp held no particle."""
    return np.asarray(record["grasped"][: GRIPPERS[Primitive.parse(record["primitive"])]]) == 0


def distance_stats(values: Sequence[float]) -> dict:
    """``count``, ``mean``, ``median`` and ``q10`` of distances (``None`` where there are none)."""
    v = np.asarray(values, dtype=np.float64)
    if not len(v):
        return {"count": 0, "mean": None, "median": None, "q10": None}
    return {"count": int(len(v)), "mean": float(v.mean()), "median": float(np.median(v)),
            "q10": float(np.quantile(v, LOW_QUANTILE))}


def primitive_summary(primitive: Primitive, records: Sequence[dict], total: int) -> dict:
    """The diagnostics of one primitive's records (``total``: all actions of the condition)."""
    out: dict = {"count": len(records), "share": len(records) / total if total else None}
    if primitive is Primitive.DONE:
        return out
    if primitive is Primitive.PICK_PLACE:
        out["pick_to_place"] = distance_stats([pick_to_place(r) for r in records])
    else:
        out["grasp_width"] = distance_stats([grasp_width(r) for r in records])
    empty = np.array([empty_grippers(r) for r in records], dtype=bool).reshape(len(records), GRIPPERS[primitive])
    out["grippers"], out["empty_grippers"] = int(empty.size), int(empty.sum())
    out["empty_rate"] = out["empty_grippers"] / out["grippers"] if empty.size else None
    out["missed_actions"] = int(empty.any(axis=1).sum())
    out["dcov_mean"] = float(np.mean([r["dcov"] for r in records])) if records else None
    return out


def summarise_actions(action_log: Sequence[Sequence[dict]]) -> dict:
    """The ``diagnostics`` of a condition from its per-trial action records: ``actions`` (all,
    Done included); ``grippers``, ``empty_grippers`` and ``empty_rate`` over every primitive;
    and ``primitives`` (one :func:`primitive_summary` per primitive, all four always present)."""
    records = [r for trial in action_log for r in trial]
    per = {p: [r for r in records if Primitive.parse(r["primitive"]) is p] for p in Primitive}
    primitives = {p.value: primitive_summary(p, per[p], len(records)) for p in Primitive}
    grippers = sum(s.get("grippers", 0) for s in primitives.values())
    empty = sum(s.get("empty_grippers", 0) for s in primitives.values())
    return {"actions": len(records), "grippers": grippers, "empty_grippers": empty,
            "empty_rate": empty / grippers if grippers else None, "primitives": primitives}


def fling_widths(action_log: Sequence[Sequence[dict]], edges: Sequence[float] = FLING_WIDTH_BINS) -> list[dict]:
    """The Flings of per-trial action records, per bin of grasp width (metres, ``[0, e0), [e0,
    e1), ..., [e_last, inf)``): ``low``, ``high`` (``None``: open), ``count`` and ``dcov_mean``
    (``None`` for none). What a fling gains depends on how far apart it holds the garment."""
    flings = [r for trial in action_log for r in trial if Primitive.parse(r["primitive"]) is Primitive.FLING]
    widths = np.array([grasp_width(r) for r in flings])
    dcov = np.array([r["dcov"] for r in flings])
    bounds = [0.0, *edges, None]
    out = []
    for low, high in zip(bounds[:-1], bounds[1:]):
        inside = (widths >= low) & (widths < (np.inf if high is None else high))
        out.append({"low": low, "high": high, "count": int(inside.sum()),
                    "dcov_mean": float(dcov[inside].mean()) if inside.any() else None})
    return out


# ------------------------------------------------------------------ table
DIAGNOSTICS_HEAD = ["method", "condition", "actions", "fling", "drag", "pick_place", "done",
                    "fling width median (m)", "drag width median (m)", "pick→place median (m)",
                    "empty grasps", "dCov fling", "dCov drag", "dCov pick_place"]


def diagnostics_rows(results: dict, conditions: Sequence[str]) -> list[list[str]]:
    """The cells of ``diagnostics.md``'s first table: one row per method x condition (columns
    in ``DIAGNOSTICS_HEAD``)."""
    return [[name, condition, *_diagnostics_cells(per[condition]["diagnostics"])]
            for name, per in results["methods"].items() for condition in conditions]


def format_diagnostics(results: dict, conditions: Sequence[str]) -> str:
    """``diagnostics.md``: one row per method x condition (:func:`diagnostics_rows`), then the
    tables by coverage band and by fling width."""
    lines = ["| " + " | ".join(DIAGNOSTICS_HEAD) + " |", "|---|---|" + "---:|" * (len(DIAGNOSTICS_HEAD) - 2)]
    lines += ["| " + " | ".join(row) + " |" for row in diagnostics_rows(results, conditions)]
    legend = ("\nPrimitive cells: count (share of all actions). Widths: metres between the two 3D grasp points; "
              "pick→place: metres carried in the table plane. Empty grasps: grippers meant to grasp that held no "
              "particle (two per fling or drag, one per pick_place). dCov: mean coverage change per action (count). "
              "See docs/results.md.\n")
    return ("\n".join(lines) + "\n" + legend + _format_bands(results, conditions) + _format_fling_widths(results, conditions)
            + _format_stopping(results, conditions) + _format_styles(results, conditions))


def trial_styles(results: dict, condition: str) -> list[str] | None:
    """The garment style of each trial of ``condition`` (``tshirt``, ``long_sleeve``, ...), read
    off its start's garment id with the run's garment settings; ``None`` when the starts are not
    procedural tops (a ``meshes`` condition) or the results do not hold them."""
    from fcbv.sim.garments import garment_styles

    starts = next(iter(results["methods"].values()))[condition].get("starts")
    settings = results.get("config", {}).get("sim", {}).get("garments")
    if not starts or settings is None or not all(isinstance(g, int) for g, _ in starts):
        return None
    return garment_styles([g for g, _ in starts], settings)


def _format_styles(results: dict, conditions: Sequence[str]) -> str:
    """FinalCovH and end coverage per garment style: which kinds of top a method fails on; empty
    when no condition's starts are procedural tops with trajectories."""
    config = results.get("config", {})
    final_actions = config.get("final_actions", 5)
    blocks = []
    for condition in conditions:
        styles = trial_styles(results, condition)
        if styles is None:
            continue
        names = sorted(set(styles))
        rows = []
        for method, per in results["methods"].items():
            trajectories = per[condition].get("trajectories")
            if not trajectories:
                return ""
            max_actions = config.get("max_actions", max(len(t) for t in trajectories) - 1)
            padded = np.stack([pad_trajectory(t, max_actions) for t in trajectories])
            final, end = coverage_after(padded, final_actions), padded[:, -1]
            cells = []
            for name in names:
                mask = np.array([s == name for s in styles])
                cells.append(f"{final[mask].mean():.2f} / {end[mask].mean():.2f}")
            rows.append(f"| {method} | {condition} | " + " | ".join(cells) + " |")
        counts = {name: styles.count(name) for name in names}
        blocks.append(f"| method | condition | " + " | ".join(f"{n} ({counts[n]})" for n in names) + " |\n|---|---|"
                      + "---:|" * len(names) + "\n" + "\n".join(rows) + "\n")
    if not blocks:
        return ""
    return ("\n### By garment style\n\n" + "\n".join(blocks)
            + f"\nFinalCovH{final_actions} / end coverage (after each trial's last action), mean over the trials whose garment is "
              f"of that style (their number in brackets).\n")


def stopping_at_threshold(trajectories: Sequence[Sequence[float]], max_actions: int, threshold: float = 0.8,
                          final_actions: int = 5) -> dict:
    """FinalCovH``final_actions`` of a condition's trials as run, and as it would be had each
    trial said Done at its first coverage ``>= threshold`` (:func:`~fcbv.eval.metrics.stopped_at`):
    both means, the paired difference (stopped minus as run) and how many trials acted on past
    the threshold within the first ``final_actions`` actions. How the episodes end: ``end_cov``,
    the mean coverage after each trial's last action (its Done or the ``max_actions`` budget),
    ``ended_above``, the trials ending at or above ``threshold``, and ``lost_after_reaching``,
    those that reached it and ended below it (a policy that does not stop in time)."""
    padded = np.stack([pad_trajectory(t, max_actions) for t in trajectories])
    stopped = stopped_at(padded, threshold)
    run, held = coverage_after(padded, final_actions), coverage_after(stopped, final_actions)
    acted_on = int((run != held).sum())
    if len(run) >= 2:
        difference = paired_difference(held, run)
    else:  # one trial: a difference without a spread
        d = float(held[0] - run[0])
        difference = {"mean": d, "ci95": float("nan"), "t": float("nan"), "above": int(d > 0), "equal": int(d == 0),
                      "below": int(d < 0), "trials": 1}
    end, reached = padded[:, -1], (padded >= threshold).any(axis=1)
    return {"final_cov": float(run.mean()), "final_cov_done_at_threshold": float(held.mean()),
            "difference": difference, "trials_acting_past_threshold": acted_on, "end_cov": float(end.mean()),
            "ended_above": int((end >= threshold).sum()), "lost_after_reaching": int((reached & (end < threshold)).sum()),
            "trials": len(end)}


def _format_stopping(results: dict, conditions: Sequence[str]) -> str:
    """The :func:`stopping_at_threshold` table; empty when the results hold no trajectories."""
    config = results.get("config", {})
    threshold, final_actions = config.get("threshold", 0.8), config.get("final_actions", 5)
    rows = []
    for name, per in results["methods"].items():
        for condition in conditions:
            trajectories = per[condition].get("trajectories")
            if not trajectories:
                return ""
            max_actions = config.get("max_actions", max(len(t) for t in trajectories) - 1)
            if max_actions < final_actions:
                return ""
            s = stopping_at_threshold(trajectories, max_actions, threshold, final_actions)
            d = s["difference"]
            rows.append(f"| {name} | {condition} | {s['final_cov']:.3f} | {s['final_cov_done_at_threshold']:.3f} | "
                        f"{d['mean']:+.3f} ± {d['ci95']:.3f} | {d['t']:.2f} | {s['trials_acting_past_threshold']} | "
                        f"{s['end_cov']:.3f} | {s['ended_above']}/{s['trials']} | {s['lost_after_reaching']} |")
    return (f"\n### Done at the threshold\n\n| method | condition | FinalCovH{final_actions} | with Done at {threshold:.2f} | "
            f"difference | t | trials acting past it | end coverage | ending >= {threshold:.2f} | reached it, ended below |\n"
            f"|---|---|---:|---:|---:|---:|---:|---:|---:|---:|\n" + "\n".join(rows) + "\n"
            f"\nFinalCovH{final_actions} as run, and had every trial said Done at its first coverage >= {threshold:.2f} "
            f"(that coverage kept): a positive difference is what acting on past the threshold lost, a negative one "
            f"what it gained; trials acting past it: those whose coverage after {final_actions} actions differs. "
            f"End coverage: after each trial's last action (its Done or the budget of {max_actions}); the last two "
            f"columns count the trials that end at or above {threshold:.2f}, and those that reached it and ended below.\n"
            + _format_paired_end(results, conditions))


def _format_paired_end(results: dict, conditions: Sequence[str]) -> str:
    """Per reference of the run's ``paired_with``: every other method's end coverage against it,
    trial by trial on the identical starts (:func:`~fcbv.eval.metrics.paired_difference`)."""
    config = results.get("config", {})
    methods = results["methods"]
    blocks = []
    for reference in config.get("paired_with", []):
        if reference not in methods:
            continue
        for condition in conditions:
            base = [t[-1] for t in methods[reference][condition]["trajectories"]]
            if len(base) < 2:
                return ""
            lines = [f"\nEnd coverage paired against {reference}, {condition} garments ({len(base)} identical starts):\n",
                     "| method | Δ end coverage ↑ | t | above/equal/below |", "|---|---:|---:|---:|"]
            for name, per in methods.items():
                if name != reference:
                    d = paired_difference(np.array([t[-1] for t in per[condition]["trajectories"]]), np.array(base))
                    lines.append(f"| {name} | {d['mean']:+.3f} ± {d['ci95']:.3f} | {d['t']:.2f} | {d['above']}/{d['equal']}/{d['below']} |")
            blocks.append("\n".join(lines) + "\n")
    return "".join(blocks)


def _action_log_table(results: dict, conditions: Sequence[str], title: str, heads: Sequence[str],
                      cells: Callable[[list], list[str]], align: str, legend: str) -> str:
    """A ``diagnostics.md`` table with one row per method x condition, whose ``cells`` come from
    that condition's action log; empty when the results hold no action logs."""
    rows = []
    for name, per in results["methods"].items():
        for condition in conditions:
            log = per[condition].get("action_log")
            if log is None:
                return ""
            rows.append("| " + " | ".join([name, condition, *cells(log)]) + " |")
    return (f"\n### {title}\n\n| method | condition | " + " | ".join(heads) + " |\n|---|---|"
            + align * len(heads) + "\n" + "\n".join(rows) + "\n" + legend)


def _format_bands(results: dict, conditions: Sequence[str]) -> str:
    """The :func:`coverage_bands` table (a cell per band)."""
    return _action_log_table(
        results, conditions, "By coverage before the action", [band_label(b) for b in coverage_bands([])],
        lambda log: [band_cell(b) for b in coverage_bands(log)], "---|",
        "\nBy the coverage before each action: actions in the band, then per primitive used: count "
        "(mean coverage change).\n")


def _format_fling_widths(results: dict, conditions: Sequence[str]) -> str:
    """The :func:`fling_widths` table (a cell per width bin: count (mean coverage change))."""
    def cells(log: list) -> list[str]:
        return [f"{b['count']}" + ("" if b["dcov_mean"] is None else f" ({b['dcov_mean']:+.3f})") for b in fling_widths(log)]

    return _action_log_table(
        results, conditions, "Flings by grasp width", [band_label(b) + " m" for b in fling_widths([])], cells, "---:|",
        "\nFlings by the distance between their two grasp points: count (mean coverage change).\n")


def rewrite_diagnostics(results_path: str | Path) -> Path:
    """``diagnostics.md`` beside a run's ``results.json``, written again from its action logs;
    returns its path."""
    path = Path(results_path)
    results = json.loads(path.read_text())
    conditions = results["config"]["conditions"]
    out = path.with_name("diagnostics.md")
    text = format_diagnostics(results, conditions)
    atomic_write_bytes(out, lambda f: f.write(text.encode()))
    return out


def _diagnostics_cells(d: dict) -> list[str]:
    p = d["primitives"]
    mix = [f"{p[k]['count']} ({_percent(p[k]['share'])})" for k in PRIMITIVE_NAMES]
    widths = [_metres(p["fling"]["grasp_width"]["median"]), _metres(p["drag"]["grasp_width"]["median"]),
              _metres(p["pick_place"]["pick_to_place"]["median"])]
    dcov = [f"{p[k]['dcov_mean']:+.3f} ({p[k]['count']})" if p[k]["count"] else "–" for k in PRIMITIVE_NAMES if k != "done"]
    return [str(d["actions"]), *mix, *widths, f"{_percent(d['empty_rate'])} ({d['empty_grippers']}/{d['grippers']})", *dcov]


def _percent(x: float | None) -> str:
    return "–" if x is None else f"{100 * x:.0f} %"


def _metres(x: float | None) -> str:
    return "–" if x is None else f"{x:.3f}"


if __name__ == "__main__":
    import sys

    for argument in sys.argv[1:] or ["--help"]:
        if argument in ("-h", "--help"):
            print("usage: python -m fcbv.eval.diagnostics RESULTS_JSON ...  (writes diagnostics.md beside each)")
            break
        try:
            print(rewrite_diagnostics(argument))
        except (OSError, ValueError, KeyError) as error:
            sys.exit(f"fcbv.eval.diagnostics: error: {argument}: not a readable fcbv evaluate results.json ({error!r})")
