"""Candidate sampling, pair scoring and the argmax, in numpy only (no torch import), shared by
the torch and ONNX Runtime policies of FCBV-Net and by the image policy of the Sim-SF baseline."""

from __future__ import annotations

import zlib
from dataclasses import dataclass
from typing import Protocol, Sequence

import numpy as np

from fcbv.vocabulary import PAIR_HEADS, PRIMITIVE_NAMES, TWO_GRIPPER_PRIMITIVES, Action

#: How :func:`choose_candidates` draws candidates from a Q map (``PolicyConfig.sampling``).
SAMPLING_MODES: tuple[str, ...] = ("spread", "topk", "stochastic")
#: Where a PickPlace puts down what it picked (``PolicyConfig.place``, :func:`place_pixel`).
PLACE_RULES: tuple[str, ...] = ("point", "mirror")
#: What every back end's ``scores`` holds (:class:`ScoringBackend`); a network with a coverage
#: head adds :data:`COVERAGE`.
SCORES: tuple[str, ...] = ("logits", "q", "descriptors")
COVERAGE = "coverage"


@dataclass
class PolicyConfig:
    """How candidates are drawn and which pairs may be taken. The paper samples candidates from
    the chosen primitive's Q maps and takes the NN_Q argmax pair; the numbers are our choices.

    ``min_grasp_width`` holds the two grippers of a Fling or Drag apart in 3D: two parallel
    grippers cannot close on one spot, and a fling needs the garment held spread. 0.15 m is the
    fling primitive's own narrowest gripper width (``FlingConfig.min_width`` of the simulator):
    a closer pair would be pulled apart as the fling lifts it.

    ``place`` says where a PickPlace lays what it picked (:func:`place_pixel`): on the place
    head's chosen point (``"point"``), or mirrored through it (``"mirror"``). The place head
    scores the observed garment's points, while a flap folded over belongs on bare table; its
    labels put that table target on the garment point nearest to it, which is on the fold.
    """

    candidates: int = 32  # our choice: points per head taken from its Q map (32 x 32 = 1,024 pairs for NN_Q)
    sampling: str = "spread"  # our choice: spread (greedy NMS on Q, see choose_candidates) | topk | stochastic (softmax(Q / temperature))
    spread: float = 0.05  # metres, our choice: spread candidates at least this far apart, 2 x the sim's 2.5 cm grasp radius
    temperature: float = 1.0  # our choice: stochastic sampling only; Q logits as they are
    min_grasp_width: float = 0.15  # metres, our choice: Fling/Drag grasps at least this far apart in 3D (the fling's narrowest width)
    max_grasp_width: float | None = None  # metres, our choice: no upper bound; else Fling/Drag pairs at most this far apart where any candidate pair fits
    num_points: int | None = None  # our choice: resample clouds to this many points (None: as observed; ONNX sets its graphs' N)
    seed: int = 0  # our choice: seeds resampling and stochastic candidates
    place: str = "point"  # our choice: point (lay it on the place head's point) | mirror (the pick mirrored through that point)
    primitives: tuple[str, ...] = PRIMITIVE_NAMES  # the primitives it may choose (the most likely of these); an ablation switch
    draws: int = 1  # our choice: 1 (one resampled cloud, as the paper); K > 1 averages the scores of K resampled clouds (average_draws)
    done_at_coverage: float | None = None  # our choice: None (the primitive head alone says Done, the paper); c: also Done where the network's coverage estimate is >= c

    def __post_init__(self) -> None:
        if self.sampling not in SAMPLING_MODES:
            raise ValueError(f"sampling must be one of {', '.join(map(repr, SAMPLING_MODES))}, got {self.sampling!r}")
        if self.spread < 0:
            raise ValueError(f"spread must be >= 0 (metres), got {self.spread}")
        if self.candidates < 1:
            raise ValueError(f"candidates must be >= 1, got {self.candidates}")
        if self.min_grasp_width < 0:
            raise ValueError(f"min_grasp_width must be >= 0 (metres), got {self.min_grasp_width}")
        if self.place not in PLACE_RULES:
            raise ValueError(f"place must be one of {', '.join(map(repr, PLACE_RULES))}, got {self.place!r}")
        if self.max_grasp_width is not None and self.max_grasp_width < self.min_grasp_width:
            raise ValueError(f"max_grasp_width ({self.max_grasp_width}) must be >= min_grasp_width ({self.min_grasp_width})")
        if self.draws < 1:
            raise ValueError(f"draws must be >= 1, got {self.draws}")
        if self.draws > 1 and self.num_points is None:
            raise ValueError("draws > 1 averages over resampled clouds: set num_points")
        if self.done_at_coverage is not None and not 0.0 < self.done_at_coverage <= 1.5:
            raise ValueError(f"done_at_coverage must be a coverage in (0, 1.5] or None, got {self.done_at_coverage}")
        self.primitives = tuple(self.primitives)
        unknown = [p for p in self.primitives if p not in PRIMITIVE_NAMES]
        if unknown or not self.primitives:
            raise ValueError(f"primitives must be a non-empty subset of {', '.join(PRIMITIVE_NAMES)}, got {list(self.primitives)}")


def choose_primitive(logits: np.ndarray, config: PolicyConfig, coverage: float | None = None) -> str:
    """The most likely primitive of ``config.primitives`` under the ``(4,)`` primitive logits;
    Done instead where ``config.done_at_coverage`` is set, Done is allowed and the network's
    ``coverage`` estimate (its coverage head's output) is at or above it."""
    if config.done_at_coverage is not None and "done" in config.primitives:
        if coverage is None:
            raise ValueError("done_at_coverage needs a network with a coverage head (net.coverage_mlp); "
                             "this one gives no coverage estimate")
        if np.float32(coverage) >= np.float32(config.done_at_coverage):  # in the network's float32
            return "done"
    allowed = np.array([name in config.primitives for name in PRIMITIVE_NAMES])
    return PRIMITIVE_NAMES[int(np.argmax(np.where(allowed, np.asarray(logits, np.float64), -np.inf)))]


def place_pixel(pick: Sequence[float], place: Sequence[float], rule: str, image_size: int | None = None) -> tuple[float, float]:
    """Where a PickPlace lays what it picked at pixel ``pick``, given the place pixel ``place``
    that a place head chose on the garment.

    - ``"point"``: at ``place`` itself.
    - ``"mirror"``: at ``2 * place - pick``, the pick mirrored through the place point. A flap
      folded over lies mirrored across its fold line; its place label (the bare-table point
      where the flap's pick belongs, moved to the nearest garment point) marks the foot of the
      fold on that line, so the mirror through it is where the pick belongs. The camera looks
      straight down, so the image is a scaled copy of the table plane and the mirror is taken
      in pixels.

    With ``image_size`` the result is kept inside the ``image_size x image_size`` image.
    """
    if rule not in PLACE_RULES:
        raise ValueError(f"place rule must be one of {', '.join(map(repr, PLACE_RULES))}, got {rule!r}")
    u, v = (float(place[0]), float(place[1])) if rule == "point" else \
        (2.0 * float(place[0]) - float(pick[0]), 2.0 * float(place[1]) - float(pick[1]))
    if image_size is not None:
        limit = image_size - 1e-3
        u, v = min(max(u, 0.0), limit), min(max(v, 0.0), limit)
    return u, v


def observation_rng(seed: int, salt: int, points: np.ndarray) -> np.random.Generator:
    """A generator seeded by ``(seed, salt)`` and the observed ``points`` ``(N, 3)`` themselves
    (their float32 bytes' CRC-32): a policy that draws from it decides a given observation the
    same way whichever observations share its batch, or came before it."""
    digest = zlib.crc32(np.ascontiguousarray(points, np.float32).tobytes())
    return np.random.default_rng([seed, salt, digest])


def resample_points(count: int | None, rng: np.random.Generator, *arrays: np.ndarray | None) -> tuple:
    """The per-point ``arrays`` (the first decides the length; ``None`` passes through) at
    ``count`` random points: without replacement when there are enough, else with it; unchanged
    when ``count`` is ``None`` or already met."""
    size = len(arrays[0])
    if count is None or size == count:
        return arrays
    keep = rng.choice(size, count, replace=size < count)
    return tuple(None if a is None else a[keep] for a in arrays)


class ScoringBackend(Protocol):
    """What a back end computes for a batch of clouds of equal size."""

    def scores(self, points: np.ndarray, colors: np.ndarray, pixels: np.ndarray) -> dict[str, np.ndarray]:
        """``(B, N, 3)``, ``(B, N, 3)``, ``(B, N, 2)`` -> ``logits (B, 4)``, ``q (B, 4, N)``,
        ``descriptors (B, 4, N, 11)`` and, from a network with a coverage head, ``coverage (B,)``."""

    def pair_values(self, first: np.ndarray, second: np.ndarray) -> np.ndarray:
        """Descriptor pairs ``(P, 11)``, ``(P, 11)`` -> NN_Q values ``(P,)``."""


def choose_candidates(q: np.ndarray, config: PolicyConfig, rng: np.random.Generator, valid: np.ndarray | None = None,
                      points: np.ndarray | None = None) -> np.ndarray:
    """Indices of candidate locations from a Q map, only where ``valid`` (a garment mask) is
    true when it is given and not empty. ``config.sampling`` picks how:

    - ``"spread"`` (default): greedy non-maximum suppression on Q in 3D. Take the best remaining
      location, drop every location within ``config.spread`` metres of its point, repeat until
      ``config.candidates`` are taken or none remain (a small garment gives fewer). Candidates
      lie pairwise at least ``spread`` apart, the first is the Q map's argmax, and a local
      maximum of Q gets one unless a higher candidate lies within ``spread`` of it, so one sharp
      blob cannot hold every candidate and the pairs NN_Q scores may span the garment. Chosen
      over sampling softmax(Q / T) with a spacing rule, which makes the deterministic policy
      random and draws low-Q points, and over splitting the garment between the arms, which
      fixes a layout (left/right of an axis that a crumpled garment lacks) that NN_Q should
      choose.
    - ``"topk"``: the ``candidates`` highest Q (ties: the lower index first); on a sharp blob
      all of them lie in it.
    - ``"stochastic"``: ``candidates`` drawn without replacement with probabilities
      softmax(Q / ``temperature``).

    Args:
        q: ``(N,)`` one head's Q over ``N`` locations.
        config: Candidate settings.
        rng: Draws the stochastic candidates.
        valid: Optional ``(N,)`` bool: where candidates may lie.
        points: ``(N, 3)`` the locations' 3D points (metres); needed by ``"spread"``.

    Returns:
        ``(K,)`` int64 location indices, best first for ``"spread"`` and ``"topk"``,
        ``K <= config.candidates``.
    """
    index = np.arange(len(q)) if valid is None or not valid.any() else np.flatnonzero(valid)
    q = np.asarray(q)[index]
    k = min(config.candidates, len(q))
    if config.sampling == "spread":
        if points is None:
            raise ValueError("sampling 'spread' needs the locations' 3D points")
        return index[spread_candidates(q, np.asarray(points)[index], k, config.spread)]
    if config.sampling == "topk":
        return index[np.argsort(-q, kind="stable")[:k]]
    logits = (q - q.max()) / config.temperature
    p = np.exp(logits)
    return index[rng.choice(len(q), size=k, replace=False, p=p / p.sum())]


def spread_candidates(q: np.ndarray, points: np.ndarray, count: int, spread: float) -> np.ndarray:
    """Greedy non-maximum suppression: up to ``count`` indices of ``q`` ``(M,)``, best first,
    whose ``points`` ``(M, 3)`` lie pairwise at least ``spread`` apart (ties: the lower index)."""
    q, points = np.asarray(q, np.float64), np.asarray(points, np.float64)
    alive = np.arange(len(q))
    chosen = []
    while len(chosen) < count and len(alive):
        best = int(alive[np.argmax(q[alive])])
        chosen.append(best)
        keep = np.square(points[alive] - points[best]).sum(axis=-1) >= spread * spread
        keep &= alive != best
        alive = alive[keep]
    return np.asarray(chosen, dtype=np.int64)


def grasp_widths(points: np.ndarray, i: np.ndarray, j: np.ndarray, min_width: float,
                 max_width: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The two-gripper rule on location pairs ``(i, j)`` (index arrays ``(P,)``) of ``points``
    ``(N, 3)``: ``width`` ``(P,)``, metres between the two points (-1 where ``i == j``: one
    location is never a pair), and ``allowed`` ``(P,)``, pairs at least ``min_width`` apart and,
    where any of those is at most ``max_width`` apart, only those."""
    width = np.where(i != j, np.linalg.norm(points[i] - points[j], axis=-1), -1.0)
    allowed = width >= min_width
    if max_width is not None and (allowed & (width <= max_width)).any():
        allowed &= width <= max_width
    return width, allowed


def pair_candidates(q: np.ndarray, primitive: str, config: PolicyConfig, rng: np.random.Generator,
                    valid: np.ndarray | None = None, points: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The candidate locations of ``primitive``'s two heads (:data:`PAIR_HEADS`) under the
    per-head Q ``(4, N)``: :func:`choose_candidates` of the first head, then of the second
    (in that order, so stochastic draws come from ``rng`` alike wherever it is called)."""
    heads = PAIR_HEADS[primitive]
    return (choose_candidates(q[heads[0]], config, rng, valid, points),
            choose_candidates(q[heads[1]], config, rng, valid, points))


def best_pair(first: np.ndarray, second: np.ndarray, descriptors: np.ndarray, points: np.ndarray, heads: tuple[int, int],
              backend: ScoringBackend, min_width: float | None, garment: np.ndarray | None = None,
              max_width: float | None = None) -> tuple[int, int, float]:
    """Score every (first, second) candidate pair with NN_Q; the argmax ``(i, j, value)``.

    For two grippers (``min_width`` given: Fling, Drag) only pairs of two locations at least
    ``min_width`` apart in 3D count. When no candidate pair is that wide, the widest candidate
    pair is taken (NN_Q breaks ties); when the garment itself is narrower than ``min_width``, or
    the candidates hold no two distinct points, the garment's two farthest-apart points. The two
    grippers never share a location (``i != j``).

    Args:
        first: ``(K1,)`` candidate location indices for p1 (head ``heads[0]``).
        second: ``(K2,)`` candidate location indices for p2 (head ``heads[1]``).
        descriptors: ``(4, N, 11)`` per-head descriptors of the ``N`` locations.
        points: ``(N, 3)`` the locations' 3D points (metres).
        heads: The heads scoring p1 and p2.
        backend: Gives NN_Q values of descriptor pairs.
        min_width: The grasp width (metres) of a two-gripper primitive; ``None`` (PickPlace, one
            gripper's two moments): no rule.
        garment: ``(M,)`` the garment's location indices, where the fallback looks (default:
            all ``N``).
        max_width: With ``min_width``: pairs at most this far apart are preferred; when no
            candidate pair lies between the two widths, the ``min_width`` rule alone applies.
    """
    i, j = np.meshgrid(first, second, indexing="ij")
    i, j = i.ravel(), j.ravel()
    values = np.asarray(backend.pair_values(descriptors[heads[0], i], descriptors[heads[1], j]), dtype=np.float64)
    if min_width is None:
        best = int(np.argmax(values))
        return int(i[best]), int(j[best]), float(values[best])
    width, wide = grasp_widths(points, i, j, min_width, max_width)
    if wide.any():
        best = int(np.argmax(np.where(wide, values, -np.inf)))
        return int(i[best]), int(j[best]), float(values[best])
    garment = np.arange(len(points)) if garment is None else np.asarray(garment)
    if len(garment) < 2:
        raise ValueError(f"a two-gripper primitive needs two locations, the garment has {len(garment)}")
    widest = int(np.lexsort((-values, -width))[0])  # widest, then best NN_Q
    if width[widest] > 0 and garment_is_wider(points[garment], points[i[widest]], min_width):
        return int(i[widest]), int(j[widest]), float(values[widest])
    a, b = (int(garment[k]) for k in farthest_pair(points[garment]))
    value = np.asarray(backend.pair_values(descriptors[heads[0], [a]], descriptors[heads[1], [b]]), dtype=np.float64)
    return a, b, float(value[0])


def garment_is_wider(points: np.ndarray, seed: np.ndarray, width: float) -> bool:
    """Whether two of ``points`` ``(M, 3)`` lie at least ``width`` apart (first: is one that
    far from the point ``seed`` ``(3,)``)."""
    if np.square(points - seed).sum(axis=-1).max() >= width * width:
        return True
    a, b = farthest_pair(points)
    return bool(np.square(points[a] - points[b]).sum() >= width * width)


def farthest_pair(points: np.ndarray, chunk: int = 1 << 20) -> tuple[int, int]:
    """Indices ``(a, b)``, ``a != b``, of the two of ``points`` ``(M, 3)``, ``M >= 2``, farthest
    apart (exact). The point farthest from the centroid and the point farthest from it give a
    pair of length ``L``; a pair is at most ``r_p + r_q`` long (``r``: distance to the
    centroid), so only points with ``r + max(r) >= L`` can beat it, and those are compared all
    against all (in row blocks of about ``chunk`` distances)."""
    points = np.asarray(points, np.float64)
    if len(points) < 2:
        raise ValueError(f"a pair needs two points, got {len(points)}")
    r = np.linalg.norm(points - points.mean(axis=0), axis=-1)
    a = int(np.argmax(r))
    b = int(np.argmax(np.square(points - points[a]).sum(axis=-1)))
    if a == b:  # every point coincides
        return 0, 1
    best, pair = float(np.square(points[a] - points[b]).sum()), (a, b)
    rim = np.flatnonzero(r + r.max() >= np.sqrt(best) * (1.0 - 1e-9))
    rim_points = points[rim]
    rows = max(1, chunk // len(rim))
    for start in range(0, len(rim), rows):
        block = rim_points[start:start + rows]
        d = np.zeros((len(block), len(rim)))
        for axis in range(3):
            t = rim_points[None, :, axis] - block[:, axis:axis + 1]
            d += t * t
        row, column = divmod(int(np.argmax(d)), len(rim))
        if d[row, column] > best:
            best, pair = float(d[row, column]), (int(rim[start + row]), int(rim[column]))
    return pair


def select_action(logits: np.ndarray, q: np.ndarray, descriptors: np.ndarray, points: np.ndarray, backend: ScoringBackend,
                  config: PolicyConfig, rng: np.random.Generator, valid: np.ndarray | None = None,
                  coverage: float | None = None) -> dict:
    """The most likely primitive (:func:`choose_primitive`) and, unless Done, its best candidate
    pair over ``N`` locations (points or pixels).

    Args:
        logits: ``(4,)`` primitive logits.
        q: ``(4, N)`` per-head Q.
        descriptors: ``(4, N, 11)`` per-head descriptors.
        points: ``(N, 3)`` the locations' 3D points in metres (a pixel's: the surface it sees);
            Fling and Drag pairs are held ``config.min_grasp_width`` apart in them.
        backend: Gives NN_Q values of descriptor pairs.
        config: Candidate and pair settings.
        rng: Draws stochastic candidates.
        valid: Optional ``(N,)`` bool: where candidates may lie.
        coverage: The network's coverage estimate, where it has a coverage head.

    Returns:
        ``primitive``, ``probabilities``, ``coverage_estimate`` (``coverage``), ``value``
        (``None`` for Done), ``index`` ``(i, j)`` of the pair's locations (``(-1, -1)`` for
        Done) and placeholders ``p1``/``p2`` (pixels) and ``p1_xyz``/``p2_xyz`` that the
        caller fills.
    """
    points = np.asarray(points)
    if points.ndim != 2 or points.shape[-1] != 3:
        raise ValueError(f"points must be the locations' 3D points (N, 3), got shape {points.shape}")
    logits = np.asarray(logits, dtype=np.float64)
    probabilities = np.exp(logits - logits.max())
    probabilities /= probabilities.sum()
    primitive = choose_primitive(logits, config, coverage)
    decision = {"primitive": primitive, "probabilities": probabilities.tolist(), "value": None,
                "coverage_estimate": None if coverage is None else float(coverage),
                "p1": (0.0, 0.0), "p2": (0.0, 0.0), "p1_xyz": None, "p2_xyz": None, "index": (-1, -1)}
    if primitive != "done":
        heads = PAIR_HEADS[primitive]
        first, second = pair_candidates(q, primitive, config, rng, valid, points)
        two_grippers = primitive in TWO_GRIPPER_PRIMITIVES
        min_width = config.min_grasp_width if two_grippers else None
        max_width = config.max_grasp_width if two_grippers else None
        garment = None if valid is None or not valid.any() else np.flatnonzero(valid)
        i, j, value = best_pair(first, second, descriptors, points, heads, backend, min_width, garment, max_width)
        decision.update(index=(i, j), value=value)
    return decision


def decision_action(decision: dict, points: bool = False) -> Action:
    """The :class:`~fcbv.vocabulary.Action` of a decision (:meth:`SelectingPolicy.decide`): its
    primitive and pixels and, with ``points``, the 3D points it chose (``p1_xyz``, and
    ``p2_xyz`` for Fling and Drag; a PickPlace places at the table point under ``p2``, so its
    second point is ``None``), which the environment then grasps at instead of casting rays."""
    if not points or decision["primitive"] == "done":
        return Action(decision["primitive"], decision["p1"], decision["p2"])
    second = None if decision["primitive"] == "pick_place" else decision["p2_xyz"]
    return Action(decision["primitive"], decision["p1"], decision["p2"], points=(decision["p1_xyz"], second))


class SelectingPolicy:
    """``act(observation) -> Action`` over any :class:`ScoringBackend`; given a list of
    observations, ``act(observations) -> list[Action]``, one per observation, decided as one
    batch: the :class:`fcbv.policy.base.Policy` call every rollout makes. A decision depends on
    its observation alone (:meth:`rng`), so :meth:`reset` has nothing to forget and the policy
    never reads the environment.

    Its grasps are observed cloud points, so it knows them in 3D; ``points=True`` puts them into
    its actions (:attr:`~fcbv.vocabulary.Action.points`, :func:`decision_action`), for a caller
    that executes the 3D points itself (a robot) rather than the pixels. The default leaves
    them out, and the simulator casts the pixels' rays: in a batch of environments a cloud point
    carries the float32 round-off of its environment's place in the observation's shared mesh
    (below a micrometre), while the ray cast of the pixel, each environment alone, is
    independent of the batch, and recorded pixels replay to the same state.

    Args:
        backend: Scores clouds (torch model, ONNX Runtime session).
        config: Candidate and pair settings.
        points: Actions carry their 3D points.
    """

    name = "fcbv"
    source = "self_supervised"

    def __init__(self, backend: ScoringBackend, config: PolicyConfig | None = None, points: bool = False) -> None:
        self.backend, self.config, self.points = backend, config or PolicyConfig(), points

    def rng(self, observation) -> np.random.Generator:
        """The generator of an observation's random draws (resampling, stochastic candidates):
        :func:`observation_rng` of its points, so a decision depends on the observation alone."""
        return observation_rng(self.config.seed, 13, observation.points)

    def decide(self, observations: Sequence, maps: bool = False) -> list[dict]:
        """Per observation: ``primitive``, ``p1``/``p2`` pixels, ``p1_xyz``/``p2_xyz`` their
        points, ``index`` their point indices, ``value`` (NN_Q logit of the pair; ``None`` for
        Done) and the primitive ``probabilities``. ``maps``: also the per-location Q logits of
        every head, ``q`` ``(4, N)`` in :data:`~fcbv.vocabulary.HEADS` order, at
        ``pixels`` ``(N, 2)`` (what a figure of the decision draws)."""
        rngs = [self.rng(obs) for obs in observations]
        inputs = self._inputs(observations, rngs)
        points, colors, pixels = inputs[:3]
        scores = self.backend.scores(*inputs)
        if self.config.draws > 1:
            more = []
            for _ in range(self.config.draws - 1):  # the generators go on: each draw another subset
                inputs = self._inputs(observations, rngs)
                more.append((inputs[2], self.backend.scores(*inputs)))
            scores = average_draws(scores, pixels, more)
        out = []
        for b in range(len(points)):
            decision = select_action(scores["logits"][b], scores["q"][b], scores["descriptors"][b], points[b], self.backend,
                                     self.config, rngs[b], coverage=_estimate(scores, b))
            if maps:
                decision.update(q=np.asarray(scores["q"][b]), pixels=np.asarray(pixels[b]))
            if decision["primitive"] != "done":
                i, j = decision["index"]
                decision.update(p1=tuple(map(float, pixels[b][i])), p2=tuple(map(float, pixels[b][j])),
                                p1_xyz=tuple(map(float, points[b][i])), p2_xyz=tuple(map(float, points[b][j])))
                self.lay(decision, observations[b])
            out.append(decision)
        return out

    def candidate_pairs(self, observation, primitive: str) -> list[tuple[tuple[float, float], tuple[float, float]]]:
        """Every pair of ``primitive`` that this policy's NN_Q would rank on ``observation``:
        the candidates of the primitive's two heads (:func:`choose_candidates`, on the cloud
        resampled as :meth:`decide` resamples it), as ``(p1, p2)`` pixel pairs; for Fling and
        Drag only two distinct points ``min_grasp_width`` to ``max_grasp_width`` apart (where
        any such pair exists). A PickPlace's ``p2`` is the place head's point as scored (not
        laid by ``config.place``). Done has none."""
        if primitive not in PAIR_HEADS:
            return []
        rng = self.rng(observation)
        inputs = self._inputs([observation], [rng])
        scores = self.backend.scores(*inputs)
        p, px = inputs[0][0], inputs[2][0]
        first, second = pair_candidates(scores["q"][0], primitive, self.config, rng, None, p)
        i, j = (a.ravel() for a in np.meshgrid(first, second, indexing="ij"))
        if primitive in TWO_GRIPPER_PRIMITIVES:
            _, allowed = grasp_widths(p, i, j, self.config.min_grasp_width, self.config.max_grasp_width)
            i, j = i[allowed], j[allowed]
        return [(tuple(map(float, px[a])), tuple(map(float, px[b]))) for a, b in zip(i, j)]

    def lay(self, decision: dict, observation) -> None:
        """Move a PickPlace decision's ``p2`` (and ``p2_xyz``) to where ``config.place`` lays the
        pick (:func:`place_pixel`; inside the observation's image when it has one). Mirrored,
        ``p2_xyz`` is the table point ``2 * p2_xyz - p1_xyz`` at ``z = 0``."""
        if decision["primitive"] != "pick_place" or self.config.place == "point":
            return
        mask = getattr(observation, "mask", None)
        size = None if mask is None else int(np.asarray(mask).shape[-1])
        decision["p2"] = place_pixel(decision["p1"], decision["p2"], self.config.place, size)
        (x1, y1, _), (x2, y2, _) = decision["p1_xyz"], decision["p2_xyz"]
        decision["p2_xyz"] = (2.0 * x2 - x1, 2.0 * y2 - y1, 0.0)

    def reset(self, env=None) -> None:
        """Nothing to forget between episodes (:class:`fcbv.policy.base.Policy`); ``env`` is not read."""

    def act(self, observations):
        """The action for one observation, or the list of actions for a list (or tuple) of
        observations (:meth:`act_batch`)."""
        if isinstance(observations, (list, tuple)):
            return self.act_batch(observations)
        return self.act_batch([observations])[0]

    def act_batch(self, observations: Sequence) -> list[Action]:
        """One action per observation, the observations scored as one batch."""
        return [decision_action(d, self.points) for d in self.decide(observations)]

    def _inputs(self, observations: Sequence, rngs: Sequence[np.random.Generator]) -> tuple[np.ndarray, ...]:
        """The back end's inputs: ``points``, ``colors``, ``pixels``, each resampled to
        ``num_points``, and for a back end that reads them (``needs_canonical``) the points'
        canonical coordinates, resampled alike."""
        n = self.config.num_points
        canonical = bool(getattr(self.backend, "needs_canonical", False))
        columns: list[list[np.ndarray]] = [[], [], [], []] if canonical else [[], [], []]
        for obs, rng in zip(observations, rngs):
            arrays = [obs.points, obs.colors, obs.pixels]
            if canonical:
                if getattr(obs, "canonical", None) is None:
                    raise ValueError("this model reads each point's canonical coordinates (input_features canonical, a "
                                     "privileged ablation): only the simulator's observations carry them")
                arrays.append(obs.canonical)
            for column, a in zip(columns, resample_points(n, rng, *(np.asarray(a, np.float32) for a in arrays))):
                column.append(a)
        if len({len(p) for p in columns[0]}) != 1:
            raise ValueError("observations of one batch must have equal point counts; set PolicyConfig.num_points")
        return tuple(np.stack(column) for column in columns)


def average_draws(scores: dict[str, np.ndarray], pixels: np.ndarray,
                  more: Sequence[tuple[np.ndarray, dict[str, np.ndarray]]]) -> dict[str, np.ndarray]:
    r"""The scores of one resampled cloud averaged with those of other draws of the same
    observations, on the first draw's locations.

    A decision reads one random subset of the observed points, and its argmax moves with the
    subset; averaging ``K`` subsets smooths that draw noise. Each other draw's per-location
    values are carried to the first draw's locations by the nearest pixel
    (:func:`nearest_indices`), then ``logits``, ``q`` and ``descriptors`` are averaged:

    .. math::
        \bar q_h(i) = \frac{1}{K} \sum_{k=0}^{K-1} q^{(k)}_h\big(\mathrm{nn}_k(u_i)\big)

    Args:
        scores: The first draw's ``logits (B, 4)``, ``q (B, 4, N)``, ``descriptors (B, 4, N, 11)``
            and, from a network with a coverage head, ``coverage (B,)`` (averaged as the logits).
        pixels: ``(B, N, 2)`` the first draw's pixels.
        more: ``(pixels (B, N', 2), scores)`` of each other draw.
    """
    logits = np.asarray(scores["logits"], np.float64).copy()
    q = np.asarray(scores["q"], np.float64).copy()
    descriptors = np.asarray(scores["descriptors"], np.float64).copy()
    for other_pixels, other in more:
        logits += np.asarray(other["logits"], np.float64)
        for b in range(len(pixels)):
            index = nearest_indices(pixels[b], other_pixels[b])
            q[b] += np.asarray(other["q"][b], np.float64)[:, index]
            descriptors[b] += np.asarray(other["descriptors"][b], np.float64)[:, index]
    k = 1 + len(more)
    out = {"logits": (logits / k).astype(np.float32), "q": (q / k).astype(np.float32),
           "descriptors": (descriptors / k).astype(np.float32)}
    if COVERAGE in scores:
        out[COVERAGE] = np.mean([scores[COVERAGE], *(other[COVERAGE] for _, other in more)], axis=0).astype(np.float32)
    return out


def _estimate(scores: dict[str, np.ndarray], b: int) -> float | None:
    """Observation ``b``'s coverage estimate in a scores dict, ``None`` where the network has no
    coverage head."""
    return None if COVERAGE not in scores else float(scores[COVERAGE][b])


class ImageScoringBackend(Protocol):
    """What an image back end (Sim-SF) computes for a batch of observations."""

    def scores_images(self, rgb: np.ndarray, depth: np.ndarray, mask: np.ndarray) -> dict[str, np.ndarray]:
        """``rgb (B, S, S, 3)`` uint8, ``depth (B, S, S)`` metres, ``mask (B, S, S)`` bool ->
        ``logits (B, 4)``, per pixel (``N = S * S``, row-major) ``q (B, 4, N)`` and ``descriptors
        (B, 4, N, 11)``."""

    def pair_values(self, first: np.ndarray, second: np.ndarray) -> np.ndarray:
        """Descriptor pairs ``(P, 11)``, ``(P, 11)`` -> NN_Q values ``(P,)``."""


def pixel_centres(size: int) -> np.ndarray:
    """``(S * S, 2)`` continuous ``(u, v)`` of the pixel centres, row-major (as
    :func:`fcbv.models.sim_sf.pixel_centres`)."""
    v, u = np.meshgrid(np.arange(size, dtype=np.float32) + 0.5, np.arange(size, dtype=np.float32) + 0.5, indexing="ij")
    return np.stack([u.ravel(), v.ravel()], axis=-1)


def nearest_indices(queries: np.ndarray, targets: np.ndarray, chunk: int = 1 << 20) -> np.ndarray:
    """For each of ``queries`` ``(M, 2)`` the index of the nearest of ``targets`` ``(K, 2)``
    (squared distances in float32, the first index on ties), ``(M,)`` int64, in row blocks of
    about ``chunk`` distances."""
    queries, targets = np.asarray(queries, np.float32), np.asarray(targets, np.float32)
    if len(targets) == 0:
        raise ValueError("no target points to be nearest to")
    out = np.empty(len(queries), np.int64)
    tu, tv = np.ascontiguousarray(targets[:, 0]), np.ascontiguousarray(targets[:, 1])
    rows = max(1, chunk // len(targets))
    for start in range(0, len(queries), rows):
        block = queries[start:start + rows]
        d = tu[None] - block[:, :1]
        np.multiply(d, d, out=d)
        dv = tv[None] - block[:, 1:]
        np.multiply(dv, dv, out=dv)
        d += dv
        out[start:start + rows] = d.argmin(axis=1)
    return out


class ImageSelectingPolicy(SelectingPolicy):
    """``act(observation) -> Action`` (a list of actions for a list, as :class:`SelectingPolicy`)
    for a network that scores the observation's images pixel by pixel (Sim-SF): the same
    primitive choice, candidates and NN_Q argmax as
    :class:`SelectingPolicy`, candidates only on the garment mask's pixels. A pixel's 3D point
    is the observed cloud's point nearest to it on the image (the cloud is the observation's ray
    hits, so this is the surface the pixel sees); the grasp width is measured between these.
    With ``points=True`` its actions carry these nearest cloud points, which lie near, not at,
    the surface point its pixel centre's ray hits (within the cloud's spacing, about a pixel),
    so in the simulator they grasp slightly elsewhere than its pixels do.

    Args:
        backend: Scores images (:class:`ImageScoringBackend`).
        config: Candidate and pair settings (``num_points`` is not used: images are whole).
    """

    name = "sim-sf"

    def decide(self, observations: Sequence, maps: bool = False) -> list[dict]:
        """As :meth:`SelectingPolicy.decide`; ``index`` holds flat pixel indices ``v * S + u``
        and ``maps`` gives every pixel centre's Q."""
        rgb, depth, mask = (np.stack([np.asarray(getattr(o, key)) for o in observations]) for key in ("rgb", "depth", "mask"))
        if rgb.ndim != 4 or rgb.shape[1] != rgb.shape[2] or rgb.shape[-1] != 3:
            raise ValueError(f"observation images must be square (S, S, 3) RGB, got {rgb.shape[1:]}")
        mask = mask.astype(bool)
        scores = self.backend.scores_images(rgb, depth, mask)
        pixels = pixel_centres(rgb.shape[1])
        out = []
        for b, obs in enumerate(observations):
            valid = mask[b].ravel()
            coverage = _estimate(scores, b)
            points = self.pixel_points(obs, pixels, valid) if choose_primitive(scores["logits"][b], self.config, coverage) != "done" \
                else np.zeros((len(pixels), 3), np.float32)  # Done: no pair, no points needed
            decision = select_action(scores["logits"][b], scores["q"][b], scores["descriptors"][b], points, self.backend,
                                     self.config, self.rng(obs), valid, coverage)
            if maps:
                decision.update(q=np.asarray(scores["q"][b]), pixels=pixels)
            if decision["primitive"] != "done":
                for key, flat in zip(("p1", "p2"), decision["index"]):
                    decision[key] = tuple(map(float, pixels[flat]))
                    decision[f"{key}_xyz"] = tuple(map(float, points[flat]))
                self.lay(decision, obs)
            out.append(decision)
        return out

    @staticmethod
    def pixel_points(observation, pixels: np.ndarray, valid: np.ndarray) -> np.ndarray:
        """``(S * S, 3)``: each candidate pixel's point (where ``valid`` ``(S * S,)``, or every
        pixel when it is empty) is the observed cloud's point nearest to it on the image; other
        pixels are NaN."""
        where = valid if valid.any() else np.ones_like(valid)
        cloud_pixels, cloud = np.asarray(observation.pixels, np.float32), np.asarray(observation.points, np.float32)
        points = np.full((len(pixels), 3), np.nan, np.float32)
        points[where] = cloud[nearest_indices(pixels[where], cloud_pixels)]
        return points
