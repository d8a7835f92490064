"""Which primitive labels the class loss learns from: the paper's reward gate.

FCBV-Net's primitive head is trained by cross-entropy only on transitions whose reward clears
``r_c`` (paper: 0.3), since a low-reward action is no evidence that its primitive was right.
Done never changes coverage (r = 0), so annotated Done labels are kept regardless (our choice).

``scope`` says which labels the gate applies to. ``"all"`` (the paper's wording) gates
annotations too; with our reward ``r = tanh(2 dCov)`` a label passes only when the action gained
more than 0.155 coverage, which the late primitives cannot: Drag and PickPlace start from a
mostly flat garment (the oracle uses them above 0.75) and gain 0.04-0.08 on average, so in the
CPU-scale oracle data 0 of the Drags and 1 of 45 PickPlaces pass and the primitive head learns
Fling and Done only. ``"self_supervised"`` (our choice, the default) trusts the annotator's
choice of primitive whatever its outcome and gates only the self-supervised labels, whose
primitive is evidence only when it paid off.

:func:`class_gate` is the one definition of that rule: ``class_loss`` applies it to tensors, and
``fcbv data info`` to a dataset's arrays. It uses comparisons and bitwise operators only, so it
runs unchanged on NumPy arrays and torch tensors without importing torch here.
"""

from __future__ import annotations

from typing import TypeVar

import numpy as np

from fcbv.vocabulary import Primitive

#: Paper: the class loss applies only where r > r_c = 0.3.
CLASS_REWARD_THRESHOLD: float = 0.3
#: Index of Done in the primitive labels (the order of :class:`~fcbv.sim.primitives.Primitive`).
DONE_INDEX: int = list(Primitive).index(Primitive.DONE)
#: Which labels the reward gate applies to (see the module docstring).
GATE_SCOPES: tuple[str, ...] = ("self_supervised", "all")

ArrayT = TypeVar("ArrayT")


def class_gate(primitive: ArrayT, reward: ArrayT, annotated: ArrayT, threshold: float = CLASS_REWARD_THRESHOLD,
               scope: str = "self_supervised") -> ArrayT:
    """Which labels the primitive class loss uses: ``r > threshold``, or an annotated Done, or
    (``scope="self_supervised"``) any annotated label.

    Args:
        primitive: Primitive indices ``(T,)`` (integer array or tensor).
        reward: Rewards ``(T,)``.
        annotated: Whether each label is an annotation ``(T,)`` (bool).
        threshold: ``r_c``.
        scope: ``"self_supervised"`` (gate those only) or ``"all"`` (gate annotations too).

    Returns:
        A boolean mask ``(T,)`` of the same kind as the inputs.
    """
    if scope not in GATE_SCOPES:
        raise ValueError(f"class gate scope must be one of {GATE_SCOPES}, got {scope!r}")
    trusted = annotated if scope == "self_supervised" else (primitive == DONE_INDEX) & annotated
    return (reward > threshold) | trusted


def check_done_coverage(done_coverage: float | None) -> None:
    """A ``ValueError`` unless ``done_coverage`` is ``None`` or a coverage in ``(0, 1]``."""
    if done_coverage is not None and not 0.0 < done_coverage <= 1.0:
        raise ValueError(f"done_coverage must be a coverage in (0, 1] or None, got {done_coverage}")


def class_targets(primitive: ArrayT, coverage_before: ArrayT, annotated: ArrayT, done_coverage: float | None = None) -> ArrayT:
    """The primitive class labels: the executed primitive, except that with ``done_coverage``
    every annotated label whose state's coverage was already at or above it is Done.

    The annotator (the oracle) acts on until its own Done threshold (0.92 coverage) with
    precise late PickPlaces and Drags; a learned policy that imitates that choice keeps acting on
    nearly smooth garments with actions it does not place as well. ``done_coverage`` gives
    Done its own learning signal, the state's coverage (our choice; the paper says only that
    its Done classification "utilizes a distinct learning signal"). The relabelled
    transitions keep their actions for the Q maps and NN_Q; only the class target changes.

    Args:
        primitive: Executed primitive indices ``(T,)`` (integer array or tensor).
        coverage_before: Coverage of each transition's state ``(T,)``.
        annotated: Whether each label is an annotation ``(T,)`` (bool).
        done_coverage: ``None`` (the executed primitive throughout) or a coverage in ``(0, 1]``.

    Returns:
        Primitive indices ``(T,)`` of the same kind as ``primitive``.
    """
    check_done_coverage(done_coverage)
    if done_coverage is None:
        return primitive
    relabel = annotated & (coverage_before >= done_coverage)
    return primitive + (DONE_INDEX - primitive) * relabel


def gated_counts(data: dict[str, np.ndarray], threshold: float = CLASS_REWARD_THRESHOLD, scope: str = "self_supervised") -> dict[str, int]:
    """Per primitive, how many of a dataset's labels pass :func:`class_gate` (``data`` holds the
    shard fields ``primitive``, ``reward`` and ``source``, each ``(T,)``)."""
    primitive = np.asarray(data["primitive"]).astype(np.int64)
    use = class_gate(primitive, np.asarray(data["reward"]), np.asarray(data["source"]) == "annotated", threshold, scope)
    counts = np.bincount(primitive[use], minlength=len(Primitive))
    return {p.value: int(n) for p, n in zip(Primitive, counts)}
