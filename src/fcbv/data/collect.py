"""The collector: runs a policy in batched environments and records transitions as shards.

Episodes are numbered 0, 1, 2, ...; episode ``k`` is always the same garment (drawn from the
configured split with ``np.random.default_rng([seed, k])``) with crumple seed ``seed * 100003 + k``,
so a collection is reproducible and a killed collector, run again, skips the episodes already
in the manifest and continues to the target count without duplicates. Shards hold whole batches
of episodes; the last one is cut to reach the target exactly.

Policies implement ``act(env, observations) -> list[Action]`` and name the ``source`` of their
labels: the oracle's are ``"annotated"`` (the paper's human weights apply), every other policy's
``"self_supervised"``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Protocol, Sequence

import numpy as np

from fcbv.data.oracle import Oracle, OracleConfig
from fcbv.data.shards import ShardWriter, concatenate
from fcbv.sim.camera import Observation
from fcbv.sim.env import Action, GarmentEnv, SimConfig
from fcbv.sim.primitives import Primitive


class CollectPolicy(Protocol):
    name: str
    source: str

    def act(self, env: GarmentEnv, observations: Sequence[Observation]) -> list[Action]: ...


@dataclass
class RandomPolicyConfig:
    """Random valid actions; our choices."""

    primitive_weights: tuple[float, float, float, float] = (0.4, 0.3, 0.3, 0.0)  # fling, drag, pick_place, done


class OraclePolicy:
    name = "oracle"
    source = "annotated"

    def __init__(self, config: OracleConfig | None = None) -> None:
        self.config = config or OracleConfig()

    def act(self, env: GarmentEnv, observations: Sequence[Observation]) -> list[Action]:
        return Oracle(env, self.config).act()


class RandomPolicy:
    """A random primitive with two random pixels of the garment mask (PickPlace places at a
    random pixel of the image)."""

    name = "random"
    source = "self_supervised"

    def __init__(self, seed: int = 0, config: RandomPolicyConfig | None = None) -> None:
        self.config = config or RandomPolicyConfig()
        self.rng = np.random.default_rng([seed, 7])

    def act(self, env: GarmentEnv, observations: Sequence[Observation]) -> list[Action]:
        weights = np.asarray(self.config.primitive_weights, dtype=np.float64)
        weights = weights / weights.sum()
        actions = []
        for obs in observations:
            rows, cols = np.nonzero(obs.mask)
            pick = self.rng.integers(len(rows), size=2)
            p1, p2 = [(cols[i] + self.rng.random(), rows[i] + self.rng.random()) for i in pick]
            primitive = list(Primitive)[self.rng.choice(len(weights), p=weights)]
            if primitive is Primitive.PICK_PLACE:
                p2 = tuple(self.rng.uniform(0.0, obs.mask.shape[1] - 1e-3, 2))
            actions.append(Action(primitive, p1, p2))
        return actions


class EpsilonMixture:
    """With probability ``epsilon`` per environment a random action, else the base policy's."""

    source = "self_supervised"

    def __init__(self, base: CollectPolicy, epsilon: float, seed: int = 0) -> None:
        if not 0.0 <= epsilon <= 1.0:
            raise ValueError(f"epsilon must lie in [0, 1], got {epsilon}")
        self.base, self.epsilon = base, epsilon
        self.random = RandomPolicy(seed)
        self.rng = np.random.default_rng([seed, 11])
        self.name = f"{base.name}+eps{epsilon:g}"

    def act(self, env: GarmentEnv, observations: Sequence[Observation]) -> list[Action]:
        base = self.base.act(env, observations)
        explore = self.random.act(env, observations)
        coin = self.rng.random(len(base)) < self.epsilon
        return [e if c else b for b, e, c in zip(base, explore, coin)]


@dataclass
class CollectConfig:
    """One collection run; configs/collect/*.yaml hold instances of it."""

    out: str = "data/oracle"  # dataset folder (shards + manifest)
    target: int = 200  # transitions; paper: 200 annotated to start the iterative recipe
    policy: str = "oracle"  # oracle | random | mixture (oracle + epsilon-random) | model (FCBV-Net + epsilon-random)
    epsilon: float = 0.2  # mixture and model: share of random actions; our choice
    checkpoint: str | None = None  # model: the FCBV-Net checkpoint (fcbv fit)
    model_device: str = "cpu"  # model: where the network runs
    split: str = "train"  # garments of this split
    batch_size: int = 8  # environments simulated together (one shard per batch)
    max_steps: int = 4  # actions per episode; our choice (the oracle is done in ~3)
    seed: int = 0
    device: str = "cpu"
    sim: SimConfig = field(default_factory=SimConfig)
    oracle: OracleConfig = field(default_factory=OracleConfig)


def make_policy(config: CollectConfig) -> CollectPolicy:
    if config.policy == "oracle":
        return OraclePolicy(config.oracle)
    if config.policy == "random":
        return RandomPolicy(config.seed)
    if config.policy == "mixture":
        return EpsilonMixture(OraclePolicy(config.oracle), config.epsilon, config.seed)
    if config.policy == "model":
        if not config.checkpoint:
            raise ValueError("policy 'model' needs checkpoint: the FCBV-Net checkpoint written by fcbv fit")
        from fcbv.policy.select import PolicyConfig
        from fcbv.policy.torch_backend import ModelCollectPolicy, torch_policy

        model = ModelCollectPolicy(torch_policy(config.checkpoint, PolicyConfig(seed=config.seed), config.model_device))
        return EpsilonMixture(model, config.epsilon, config.seed) if config.epsilon > 0 else model
    raise ValueError(f"unknown policy {config.policy!r}; expected oracle, random, mixture or model")


def episode_garment(env: GarmentEnv, config: CollectConfig, episode: int) -> int:
    ids = env.registry.train_ids if config.split == "train" else env.registry.unseen_ids
    return int(np.random.default_rng([config.seed, episode]).choice(list(ids)))


def episode_seed(config: CollectConfig, episode: int) -> int:
    return config.seed * 100003 + episode


def collect(config: CollectConfig, policy: CollectPolicy | None = None, progress: bool = True) -> ShardWriter:
    """Collect until the dataset at ``config.out`` holds ``config.target`` transitions."""
    if config.split not in ("train", "unseen"):
        raise ValueError(f"split must be 'train' or 'unseen', got {config.split!r}")
    if config.target < 0 or config.batch_size < 1 or config.max_steps < 1:
        raise ValueError("target must be >= 0, batch_size and max_steps >= 1")
    policy = policy or make_policy(config)
    metadata = {"policy": policy.name, "split": config.split, "seed": config.seed, "max_steps": config.max_steps}
    writer = ShardWriter(config.out, metadata)
    env = GarmentEnv(config.sim, device=config.device)
    done_episodes = writer.episodes
    next_episode = 0
    rewards: list[float] = []
    start, start_count = time.perf_counter(), writer.count
    bar = _Progress(config.target, writer.count, enabled=progress)
    try:
        while writer.count < config.target:
            episodes = []
            while len(episodes) < config.batch_size:
                if next_episode not in done_episodes:
                    episodes.append(next_episode)
                next_episode += 1
            records = run_episodes(env, policy, config, episodes)
            records = records[: config.target - writer.count]
            if records:
                writer.write(concatenate(records))
                rewards += [float(r["reward"]) for r in records]
            rate = (writer.count - start_count) / max(time.perf_counter() - start, 1e-9)
            bar.update(writer.count, float(np.mean(rewards)) if rewards else 0.0, rate)
    finally:
        bar.close()
    return writer


def run_episodes(env: GarmentEnv, policy: CollectPolicy, config: CollectConfig, episodes: Sequence[int]) -> list[dict]:
    """Run one batch of episodes to Done or ``max_steps``; one record per transition, in
    episode-then-step order."""
    garments = [episode_garment(env, config, e) for e in episodes]
    seeds = [episode_seed(config, e) for e in episodes]
    observations = env.reset(garments, seed=seeds)
    per_episode: list[list[dict]] = [[] for _ in episodes]
    for step in range(config.max_steps):
        if env.done.all():
            break
        active = ~env.done  # an episode ends with its Done (which is recorded: it is a label too)
        actions = policy.act(env, observations)
        coverage_before = env.coverage.copy()
        next_observations, rewards, coverage_after, _ = env.step(actions)
        for b, (obs, action) in enumerate(zip(observations, actions)):
            if not active[b]:
                continue
            per_episode[b].append(
                transition_record(
                    obs, action, coverage_before[b], coverage_after[b], rewards[b], policy.source,
                    policy.name, garments[b], seeds[b], step, episodes[b],
                )
            )
        observations = next_observations
    return [r for ep in per_episode for r in ep]


def transition_record(
    obs: Observation, action: Action, coverage_before: float, coverage_after: float, reward: float,
    source: str, policy: str, garment_id: int, seed: int, step: int, episode: int,
) -> dict:
    """One transition in the shard layout (:data:`fcbv.data.shards.FIELDS`)."""
    return {
        "points": obs.points,
        "colors": np.round(obs.colors * 255.0).astype(np.uint8),
        "pixels": obs.pixels,
        "depth": obs.depth,
        "rgb": obs.rgb,
        "mask": obs.mask,
        "primitive": list(Primitive).index(action.primitive),
        "p1": np.asarray(action.p1, np.float32),
        "p2": np.asarray(action.p2, np.float32),
        "coverage_before": coverage_before,
        "coverage_after": coverage_after,
        "reward": reward,
        "source": source,
        "policy": policy,
        "garment_id": garment_id,
        "seed": seed,
        "step": step,
        "episode": episode,
    }


class _Progress:
    """A rich progress bar over transitions with the mean reward and ETA."""

    def __init__(self, total: int, completed: int, enabled: bool) -> None:
        self.progress = None
        if enabled:
            from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

            self.progress = Progress(
                TextColumn("collect"), BarColumn(), MofNCompleteColumn(), TextColumn("reward {task.fields[reward]:.3f}"),
                TextColumn("{task.fields[rate]:.1f}/min"), TimeRemainingColumn(),
            )
            self.progress.start()
            self.task = self.progress.add_task("collect", total=total, completed=completed, reward=0.0, rate=0.0)

    def update(self, completed: int, reward: float, rate_per_s: float) -> None:
        if self.progress is not None:
            self.progress.update(self.task, completed=completed, reward=reward, rate=60.0 * rate_per_s)

    def close(self) -> None:
        if self.progress is not None:
            self.progress.stop()



# ------------------------------------------------------------------ re-labelling
@dataclass
class RelabelConfig:
    """Oracle re-labels of a share of the states of a self-supervised dataset (paper: 700 of
    the ~1,100 self-supervised states were re-annotated)."""

    source: str = "data/recipe/self_supervised"  # dataset whose states are re-labelled
    out: str = "data/recipe/relabelled"
    share: float = 0.64  # paper: 700 / 1,100
    batch_size: int = 8
    seed: int = 0
    device: str = "cpu"
    sim: SimConfig = field(default_factory=SimConfig)
    oracle: OracleConfig = field(default_factory=OracleConfig)


def relabel(config: RelabelConfig, progress: bool = True) -> ShardWriter:
    """Ask the oracle what it would have done in a seeded share of the source's states.

    A state is rebuilt by resetting its episode's garment and crumple seed and replaying the
    episode's recorded actions before it (environments are independent of their batch, so the
    replay reproduces the state on the CPU exactly); the oracle's action is then executed and
    recorded as an annotated transition. Resumable like :func:`collect`.
    """
    from fcbv.data.shards import read_shards

    if not 0.0 < config.share <= 1.0:
        raise ValueError(f"share must lie in (0, 1], got {config.share}")
    data, _ = read_shards(config.source)
    count = len(data["reward"])
    chosen = np.sort(np.random.default_rng(config.seed).permutation(count)[: int(round(config.share * count))])
    writer = ShardWriter(config.out, {"relabelled_from": str(config.source), "share": config.share, "seed": config.seed})
    done = writer.episodes
    todo = [int(i) for i in chosen if int(i) not in done]  # a relabel "episode" is the source index
    env = GarmentEnv(config.sim, device=config.device)
    policy = OraclePolicy(config.oracle)
    bar = _Progress(len(chosen), len(chosen) - len(todo), enabled=progress)
    start, rewards = time.perf_counter(), []
    try:
        for first in range(0, len(todo), config.batch_size):
            indices = todo[first : first + config.batch_size]
            records = _relabel_batch(env, policy, data, indices)
            writer.write(concatenate(records))
            rewards += [float(r["reward"]) for r in records]
            bar.update(len(chosen) - len(todo) + first + len(indices), float(np.mean(rewards)),
                       len(rewards) / max(time.perf_counter() - start, 1e-9))
    finally:
        bar.close()
    return writer


def _relabel_batch(env: GarmentEnv, policy: OraclePolicy, data: dict, indices: Sequence[int]) -> list[dict]:
    garments = [int(data["garment_id"][i]) for i in indices]
    seeds = [int(data["seed"][i]) for i in indices]
    steps = [int(data["step"][i]) for i in indices]
    observations = env.reset(garments, seed=seeds)
    for k in range(max(steps)):
        actions = []
        for b, i in enumerate(indices):
            if k < steps[b]:
                j = _transition_of(data, int(data["episode"][i]), k)
                actions.append(Action(list(Primitive)[int(data["primitive"][j])], tuple(data["p1"][j]), tuple(data["p2"][j])))
            else:
                actions.append(Action("done"))  # its state is reached: it holds still
        observations, _, _, _ = env.step(actions)
        env.done[:] = False
    coverage_before = env.coverage.copy()
    actions = policy.act(env, observations)
    next_observations, rewards, coverage_after, _ = env.step(actions)
    return [
        transition_record(
            observations[b], actions[b], coverage_before[b], coverage_after[b], rewards[b], policy.source,
            "oracle-relabel", garments[b], seeds[b], steps[b], i,
        )
        for b, i in enumerate(indices)
    ]


def _transition_of(data: dict, episode: int, step: int) -> int:
    hits = np.nonzero((data["episode"] == episode) & (data["step"] == step))[0]
    if len(hits) != 1:
        raise ValueError(f"the source holds {len(hits)} transitions for episode {episode}, step {step}; it cannot be replayed")
    return int(hits[0])
