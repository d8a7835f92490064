"""The collector: runs a policy in batched environments and records transitions as shards.

Episodes are numbered 0, 1, 2, ...; episode ``k`` is always the same garment (drawn from the
configured split with ``np.random.default_rng([seed, k])``) with crumple seed ``seed * 100003 + k``,
and every random draw of a policy comes from a generator of its episode, step and observation
(:func:`fcbv.policy.base.episode_rng`), so episode ``k`` holds the same transitions whenever and wherever it runs.
A killed collector, run again, skips the episodes already in the manifest and continues to the
target count without duplicates, to the dataset an uninterrupted run writes. Shards hold whole
batches of episodes; the last one is cut to reach the target exactly.

One collector writes a folder at a time (:class:`~fcbv.data.shards.FolderLock`); it touches only
its own files (:class:`~fcbv.data.shards.ShardWriter`), and the manifest keeps the settings that
decide the data (:func:`collection_settings`): a rerun with other settings is refused, naming
each difference, and a listed shard that is missing or changed is reported and collected again.

With ``workers > 1`` the batches are simulated by that many spawned processes (batch ``j`` by
worker ``j mod workers``) while this process alone writes the shards, in batch order: the
dataset is the same as with one worker, and a killed run loses at most the batches in flight.

Policies implement :class:`fcbv.policy.base.Policy` (``reset(env)``, then ``act(observations) ->
list[Action]``, run by :func:`fcbv.policy.base.run_steps`) and name the ``source`` of their
labels: the oracle's are ``"annotated"`` (the paper's human weights apply), every other policy's
``"self_supervised"``.
"""

from __future__ import annotations

import multiprocessing
import os
import queue
import signal
import threading
import time
import traceback
import warnings
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Iterator, Sequence

import numpy as np

from fcbv.data.shards import (
    FINGERPRINT, FolderLock, ShardError, ShardWarning, ShardWriter, concatenate, read_manifest, settings_fingerprint,
    sha256_of,
)
from fcbv.policy.base import Policy, run_steps
from fcbv.policy.factory import NEEDS, canonical_name
from fcbv.policy.factory import make_policy as build_policy
from fcbv.policy.oracle import OracleConfig, OraclePolicy
from fcbv.policy.select import PolicyConfig
from fcbv.sim.camera import Observation
from fcbv.sim.env import Action, GarmentEnv, SimConfig
from fcbv.vocabulary import Primitive


@dataclass
class CollectConfig:
    """One collection run; configs/collect/*.yaml hold instances of it."""

    out: str = "data/oracle"  # dataset folder (shards + manifest)
    target: int = 200  # transitions; paper: 200 annotated to start the iterative recipe
    policy: str = "oracle"  # a name of fcbv.policy.factory: oracle | random | mixture (oracle + epsilon-random) | model or fcbv (FCBV-Net + epsilon-random) | sim_sf | ugm
    epsilon: float = 0.2  # mixture and the learned policies: share of random actions; our choice
    checkpoint: str | None = None  # model/fcbv, sim_sf: the checkpoint (fcbv fit)
    model_device: str = "cpu"  # the learned policies: where the network runs
    selection: PolicyConfig = field(default_factory=PolicyConfig)  # model/fcbv, sim_sf: how it picks candidates and pairs (as an evaluated method's selection)
    split: str = "train"  # garments of this split
    batch_size: int = 8  # environments simulated together (one shard per batch)
    max_steps: int = 4  # actions per episode; our choice (the oracle is done in ~3)
    seed: int = 0
    device: str = "cpu"
    workers: int = 1  # processes simulating batches side by side (spawned, one Warp CPU thread each); 1: this process
    branches: int = 0  # our choice: 0 (none); k: per state, k alternative actions of the policy's primitive, each simulated from a copy of the state and recorded (see run_episodes)
    branch_pairs: str = "random"  # our choice: where the alternatives come from: random (observed points) | candidates (the pairs the learned policy's NN_Q ranks there)
    sim: SimConfig = field(default_factory=SimConfig)
    oracle: OracleConfig = field(default_factory=OracleConfig)

    def __post_init__(self) -> None:
        canonical_name(self.policy, "collect")  # an unknown policy fails here, before any simulation


class CollectWorkerError(RuntimeError):
    """A collector worker process failed or died; the message names the worker, its episodes
    and the worker's traceback."""


def make_policy(config: CollectConfig) -> Policy:
    """The policy ``config.policy`` names (:func:`fcbv.policy.factory.make_policy`). Its random
    draws depend on the episode and the observation only (:func:`fcbv.policy.base.episode_rng`),
    so every worker builds the same policy."""
    return build_policy(config.policy, checkpoint=config.checkpoint, selection=replace(config.selection, seed=config.seed),
                        oracle=config.oracle, epsilon=config.epsilon, seed=config.seed, device=config.model_device, what="collect")


def episode_garment(env: GarmentEnv, config: CollectConfig, episode: int) -> int:
    ids = env.registry.train_ids if config.split == "train" else env.registry.unseen_ids
    return int(np.random.default_rng([config.seed, episode]).choice(list(ids)))


def episode_seed(config: CollectConfig, episode: int) -> int:
    return config.seed * 100003 + episode


def collection_settings(config: CollectConfig, policy: Policy) -> dict:
    """The settings that decide what a collection's episodes hold, as its manifest stores them
    (with their :data:`~fcbv.data.shards.FINGERPRINT`): the acting policy's name, split, seed,
    ``max_steps`` and simulator, and those of ``config.policy``: the oracle's settings (oracle,
    mixture), ``epsilon`` (mixture, model), the checkpoint's sha256 and the selection settings
    (model).

    ``target``, ``batch_size``, ``workers``, ``out`` and the devices may change between runs:
    they decide how many episodes there are and where they run, not what an episode holds.
    """
    settings = {"policy": policy.name, "split": config.split, "seed": config.seed, "max_steps": config.max_steps,
                "sim": asdict(config.sim)}
    name = canonical_name(config.policy, "collect")
    if name in ("oracle", "mixture"):
        settings["oracle"] = asdict(config.oracle)
    if name in ("mixture", *NEEDS):
        settings["epsilon"] = config.epsilon
    if config.branches:  # absent when 0, so collections from before the setting keep their fingerprint
        settings["branches"] = config.branches
        settings["branch_min_width"] = config.selection.min_grasp_width
        if config.branch_pairs != "random":  # absent for the first rule, as above
            settings["branch_pairs"] = config.branch_pairs
    if name in NEEDS and config.checkpoint:
        settings["checkpoint_sha256"] = sha256_of(Path(config.checkpoint))
        settings["selection"] = asdict(replace(config.selection, seed=config.seed))
    return {**settings, FINGERPRINT: settings_fingerprint(settings)}


def collect(config: CollectConfig, policy: Policy | None = None, progress: bool = True) -> ShardWriter:
    """Collect until the dataset at ``config.out`` holds ``config.target`` transitions.

    The folder is locked for the run (a second collector on it is refused), and a shard that
    its manifest lists but that is missing or changed is reported (:class:`ShardWarning`) and
    its episodes collected again.

    Args:
        config: The collection settings.
        policy: A policy object instead of ``config.policy`` (with ``workers > 1`` each worker
            gets a pickled copy; by default each builds its own).
        progress: Show a progress bar.

    Raises:
        ShardError: The folder is another process's (:class:`~fcbv.data.shards.FolderLockedError`),
            holds foreign files but no manifest, or was collected with other settings.
        CollectWorkerError: A worker process raised or died (the shards written before stay).
    """
    if config.split not in ("train", "unseen"):
        raise ValueError(f"split must be 'train' or 'unseen', got {config.split!r}")
    if config.target < 0 or config.batch_size < 1 or config.max_steps < 1 or config.workers < 1:
        raise ValueError("target must be >= 0, batch_size, max_steps and workers >= 1")
    if config.branches < 0:
        raise ValueError(f"branches must be >= 0, got {config.branches}")
    if config.branch_pairs not in BRANCH_PAIRS:
        raise ValueError(f"branch_pairs must be one of {', '.join(BRANCH_PAIRS)}, got {config.branch_pairs!r}")
    given = policy
    policy = policy or make_policy(config)
    if config.branches and config.branch_pairs == "candidates":
        _ranking_policy(policy)  # a policy without candidate pairs fails here, before any simulation
    metadata = collection_settings(config, policy)
    with FolderLock(config.out):
        writer = _open_writer(config.out, metadata)
        _collect_into(writer, config, policy, given, progress)
    return writer


def _open_writer(root: str | Path, metadata: dict) -> ShardWriter:
    """The folder's writer, its bad shards left out with a :class:`ShardWarning` each."""
    writer = ShardWriter(root, metadata)
    for problem in writer.verify():
        warnings.warn(problem, ShardWarning, stacklevel=3)
    return writer


def _collect_into(writer: ShardWriter, config: CollectConfig, policy: Policy,
                  given: Policy | None, progress: bool) -> None:
    """Run the episodes ``writer`` lacks until it holds ``config.target`` transitions."""
    batches = _batches(config.batch_size, writer.episodes)
    rewards: list[float] = []
    start, start_count = time.perf_counter(), writer.count
    bar = _Progress(config.target, writer.count, enabled=progress)

    def write(records: list[dict]) -> None:
        records = records[: config.target - writer.count]  # the last shard is cut to the target
        if records:
            writer.write(concatenate(records))
            rewards.extend(float(r["reward"]) for r in records)
        rate = (writer.count - start_count) / max(time.perf_counter() - start, 1e-9)
        bar.update(writer.count, float(np.mean(rewards)) if rewards else 0.0, rate)

    try:
        if config.workers == 1:
            env = GarmentEnv(config.sim, device=config.device)
            while writer.count < config.target:
                write(run_episodes(env, policy, config, next(batches)))
        else:
            with _WorkerPool(config, given, config.workers) as pool:
                _collect_in_parallel(pool, config, writer, batches, write)
    finally:
        bar.close()


def interrupted_message(config: CollectConfig) -> str:
    """One line for a collection stopped by Ctrl-C: what its folder holds, and how to go on."""
    try:
        manifest = read_manifest(config.out)
    except ShardError:
        held = "no transitions yet"
    else:
        episodes = {e for s in manifest["shards"] for e in s["episodes"]}
        held = f"{manifest['count']} transitions of {len(episodes)} episodes (target {config.target})"
    return f"fcbv collect: interrupted; {config.out} holds {held}; run the same command again to resume"


def relabel_interrupted_message(config: "RelabelConfig") -> str:
    """One line for a re-labelling stopped by Ctrl-C: how many re-labels its folder holds, and
    how to go on."""
    try:
        held = f"{read_manifest(config.out)['count']} re-labels"
    except ShardError:
        held = "no re-labels yet"
    return (f"fcbv data relabel: interrupted; {config.out} holds {held} of states from {config.source}; "
            "run the same command again to resume")


def _batches(batch_size: int, done_episodes: set[int]) -> Iterator[list[int]]:
    """Batches of the episode numbers not yet in the dataset, in order."""
    episode = 0
    while True:
        batch = []
        while len(batch) < batch_size:
            if episode not in done_episodes:
                batch.append(episode)
            episode += 1
        yield batch


def _collect_in_parallel(pool: "_WorkerPool", config: CollectConfig, writer: ShardWriter,
                         batches: Iterator[list[int]], write) -> None:
    """Keep every worker busy while the batches in flight may not reach the target yet, and
    write finished batches strictly in batch order (so the cut falls where one worker puts it)."""
    submitted = written = 0
    finished: dict[int, list[dict]] = {}
    while writer.count < config.target:
        # every episode records at least one transition, so a batch yields >= batch_size
        while submitted - written < 2 * pool.workers:
            pending = submitted - written - len(finished)
            certain = writer.count + sum(len(r) for r in finished.values()) + pending * config.batch_size
            if certain >= config.target:
                break
            pool.submit(submitted, next(batches))
            submitted += 1
        index, records = pool.get()
        finished[index] = records
        while written in finished and writer.count < config.target:
            write(finished.pop(written))
            written += 1


def run_episodes(env: GarmentEnv, policy: Policy, config: CollectConfig, episodes: Sequence[int]) -> list[dict]:
    """Run one batch of episodes to Done or ``max_steps``; one record per transition, in
    episode-then-step order.

    With ``config.branches = k`` every action but Done also gets ``k`` alternatives of its
    primitive, each simulated from a copy of the state
    the action started from, in a second environment, and recorded after that step's own
    transition as a self-supervised transition of policy ``"<name>+branch"`` with the same
    episode and step. The episode goes on from the action the policy took. The alternatives are
    what the value head cannot learn from the policy's own rollouts: the outcomes of the pairs it
    did not choose, from the same state. ``config.branch_pairs`` says where they come from:

    - ``"random"``: :func:`fcbv.policy.exploration.alternative_actions`, Fling and Drag grasps
      at least ``config.selection.min_grasp_width`` apart;
    - ``"candidates"``: ``k`` of the pairs the learned policy's NN_Q ranks in that state
      (:meth:`fcbv.policy.select.SelectingPolicy.candidate_pairs`, drawn without replacement),
      so the alternatives are the choices it has at decision time.
    """
    garments = [episode_garment(env, config, e) for e in episodes]
    seeds = [episode_seed(config, e) for e in episodes]
    per_episode: list[list[dict]] = [[] for _ in episodes]
    acting = _RecordsStates(policy) if config.branches else policy
    side = GarmentEnv(config.sim, device=config.device, registry=env.registry) if config.branches else None
    ranker = _ranking_policy(policy) if config.branches and config.branch_pairs == "candidates" else None
    for step in run_steps(env, acting, env.reset(garments, seed=seeds), config.max_steps):
        for b in np.flatnonzero(step.active):  # an episode's Done is recorded: it is a label too
            per_episode[b].append(
                transition_record(
                    step.observations[b], step.actions[b], step.coverage_before[b], step.coverage_after[b],
                    step.rewards[b], policy.source, policy.name, garments[b], seeds[b], step.index, episodes[b],
                )
            )
        if side is not None:
            for b, record in _branch_records(side, env, acting.positions, step, config, garments, seeds, episodes, policy.name,
                                             ranker):
                per_episode[b].append(record)
    return [r for ep in per_episode for r in ep]


#: The policy name of a branching collection's alternatives is the acting policy's + this.
BRANCH_SUFFIX = "+branch"
#: Where a branching collection's alternatives come from (``CollectConfig.branch_pairs``).
BRANCH_PAIRS = ("random", "candidates")


def _ranking_policy(policy: Policy):
    """The learned policy whose candidate pairs a ``"candidates"`` branching draws from: the
    acting policy, or the one an ε-mixture wraps."""
    inner = getattr(policy, "base", policy)
    if not hasattr(inner, "candidate_pairs"):
        raise ValueError(f"branch_pairs 'candidates' draws the pairs a learned policy ranks; policy {policy.name!r} has none "
                         "(use a model policy, or branch_pairs 'random')")
    return inner


class _RecordsStates:
    """A policy that keeps, at every ``act``, the particle positions of its environment: the
    states its actions start from, which a branching collection copies."""

    def __init__(self, policy: Policy) -> None:
        self.policy, self.name, self.source = policy, policy.name, policy.source
        self.positions: list[np.ndarray] = []

    def reset(self, env: GarmentEnv) -> None:
        self.env = env
        self.policy.reset(env)

    def act(self, observations: Sequence[Observation]) -> list[Action]:
        self.positions = self.env.garment_positions()
        return self.policy.act(observations)


def _branch_records(side: GarmentEnv, env: GarmentEnv, positions: list[np.ndarray], step, config: CollectConfig,
                    garments: list[int], seeds: list[int], episodes: Sequence[int], name: str, ranker=None) -> list[tuple[int, dict]]:
    """The alternatives of one step's actions (see :func:`run_episodes`), simulated together in
    ``side``: ``(environment index, record)`` pairs; ``ranker``: the policy whose candidate
    pairs ``"candidates"`` draws from."""
    from fcbv.policy.exploration import alternative_actions

    rows, actions = [], []
    for b in np.flatnonzero(step.active):
        rng = np.random.default_rng([config.seed, int(episodes[b]), int(step.index), 19])
        if config.branch_pairs == "candidates":
            primitive = Primitive(step.actions[b].primitive)
            pairs = ranker.candidate_pairs(step.observations[b], primitive.value)
            chosen = rng.choice(len(pairs), size=min(config.branches, len(pairs)), replace=False) if pairs else []
            alternatives = [Action(primitive, *pairs[int(k)]) for k in chosen]
        else:
            alternatives = alternative_actions(step.observations[b], step.actions[b], config.branches, rng,
                                               config.selection.min_grasp_width)
        rows += [int(b)] * len(alternatives)
        actions += alternatives
    if not rows:
        return []
    side.reset([env.batch.garments[b] for b in rows], seed=[seeds[b] for b in rows], positions=[positions[b] for b in rows])
    _, rewards, after, _ = side.step(actions)
    return [
        (b, transition_record(step.observations[b], action, step.coverage_before[b], after[k], rewards[k], "self_supervised",
                              name + BRANCH_SUFFIX, garments[b], seeds[b], step.index, episodes[b]))
        for k, (b, action) in enumerate(zip(rows, actions))
    ]


def transition_record(
    obs: Observation, action: Action, coverage_before: float, coverage_after: float, reward: float,
    source: str, policy: str, garment_id: int, seed: int, step: int, episode: int,
) -> dict:
    """One transition in the shard layout (:data:`fcbv.data.shards.FIELDS`).

    A shard stores an action's pixels, not 3D points (:attr:`~fcbv.vocabulary.Action.points`):
    a recorded episode is replayed from its pixels (:func:`relabel`), which reproduces the state
    only if the pixels are what was executed, so an action with points is refused. A simulated
    observation's canonical coordinates (privileged: no camera gives them) are kept too, for
    the ablations that read them (:data:`fcbv.data.shards.OPTIONAL_FIELDS`)."""
    if action.points is not None:
        raise ValueError(f"a dataset records an action's pixels only, and this {action.primitive.value} carries 3D points "
                         f"{action.points}: its episode would not replay from the pixels; collect with a policy whose "
                         "actions have no points (the default)")
    record = {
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
    if getattr(obs, "canonical", None) is not None:
        record["canonical"] = obs.canonical
    return record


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


# ------------------------------------------------------------------ worker processes
#: Thread-count variables set to 1 for the workers (one core each; Warp's CPU launches are serial).
_THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


class _WorkerPool:
    """``workers`` spawned processes, each with its own environment and policy; worker ``w``
    runs the batches whose index is ``w`` modulo ``workers``, in order.

    :meth:`get` returns finished batches as they come and raises :class:`CollectWorkerError`
    when a worker reports an exception or dies, instead of waiting for it forever.
    """

    def __init__(self, config: CollectConfig, policy: Policy | None, workers: int) -> None:
        context = multiprocessing.get_context("spawn")
        self.workers = workers
        self.results = context.Queue()
        self.tasks = [context.Queue() for _ in range(workers)]
        self.running: dict[int, list[int]] = {}
        self.processes = [
            context.Process(target=_worker_main, args=(w, config, policy, self.tasks[w], self.results, os.getpid()),
                            name=f"fcbv-collect-{w}", daemon=True)
            for w in range(workers)
        ]
        with _single_threaded_children():
            for process in self.processes:
                process.start()

    def __enter__(self) -> "_WorkerPool":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def submit(self, index: int, episodes: list[int]) -> None:
        self.running[index] = episodes
        self.tasks[index % self.workers].put((index, episodes))

    def get(self, poll_s: float = 1.0) -> tuple[int, list[dict]]:
        """The next finished batch ``(index, records)``."""
        while True:
            try:
                status, worker, index, payload = self.results.get(timeout=poll_s)
            except queue.Empty:
                for w, process in enumerate(self.processes):
                    if not process.is_alive():
                        mine = [e for i, e in sorted(self.running.items()) if i % self.workers == w]
                        raise CollectWorkerError(
                            f"collector worker {w} died (exit code {process.exitcode}) with episodes "
                            f"{mine[0] if mine else []} to run; its own error output says why (a script "
                            "that calls collect with workers > 1 needs the `if __name__ == '__main__':` "
                            "guard of spawned processes). The shards written so far are kept: running "
                            "the same collection again resumes it"
                        ) from None
                continue
            if status == "error":
                episodes = self.running.get(index, [])
                raise CollectWorkerError(
                    f"collector worker {worker} failed on episodes {episodes}; the shards written so "
                    f"far are kept. The worker's traceback:\n{payload}"
                )
            self.running.pop(index, None)
            return index, payload

    def close(self) -> None:
        """Stop every worker now (batches still running are not needed or cannot be written)."""
        for process in self.processes:
            if process.is_alive():
                process.terminate()
        for process in self.processes:
            process.join(timeout=10.0)
            if process.is_alive():
                process.kill()
                process.join()
        for q in (*self.tasks, self.results):
            q.cancel_join_thread()
            q.close()


@contextmanager
def _single_threaded_children() -> Iterator[None]:
    """Start child processes with one BLAS/OpenMP thread each (they inherit the environment)."""
    saved = {k: os.environ.get(k) for k in _THREAD_VARIABLES}
    os.environ.update({k: "1" for k in _THREAD_VARIABLES})
    try:
        yield
    finally:
        for key, value in saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value


def _worker_main(worker: int, config: CollectConfig, policy: Policy | None, tasks, results, parent: int) -> None:
    """A worker's loop: build the environment and policy once, then run batches until told to
    stop; an exception is reported with its traceback (the main process ends the run)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the main process's to handle
    _exit_with(parent)
    setup_error = None
    try:
        env = GarmentEnv(config.sim, device=config.device)
        policy = policy if policy is not None else make_policy(config)
    except Exception:
        setup_error = traceback.format_exc()
    while (task := tasks.get()) is not None:
        index, episodes = task
        if setup_error is not None:
            results.put(("error", worker, index, setup_error))
            continue
        try:
            results.put(("ok", worker, index, run_episodes(env, policy, config, episodes)))
        except Exception:
            results.put(("error", worker, index, traceback.format_exc()))


def _exit_with(parent: int, poll_s: float = 2.0) -> None:
    """End this process when ``parent`` is gone (a main process killed without clean-up)."""

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(poll_s)
        os._exit(1)

    threading.Thread(target=watch, name="fcbv-parent-watch", daemon=True).start()



# ------------------------------------------------------------------ re-labelling
@dataclass
class RelabelConfig:
    """Oracle re-labels of a share of the states of a self-supervised dataset (paper: 700 of
    the ~1,100 self-supervised states were re-annotated)."""

    source: str = "data/recipe/self_supervised"  # dataset whose states are re-labelled
    out: str = "data/recipe/relabelled"
    share: float = 0.64  # paper: 700 / 1,100
    limit: int | None = None  # re-label only the first `limit` chosen states (in source order); may change between runs of one folder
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
    recorded as an annotated transition. Resumable like :func:`collect`. The chosen states are
    taken in source order, so ``limit`` stops a run after the first ones (a later run without it
    goes on to the rest, in the same folder: like ``collect``'s ``target`` it is no part of the
    folder's fingerprint).
    """
    from fcbv.data.shards import read_shards

    if not 0.0 < config.share <= 1.0:
        raise ValueError(f"share must lie in (0, 1], got {config.share}")
    if config.limit is not None and config.limit < 0:
        raise ValueError(f"limit must be >= 0 (or None: every chosen state), got {config.limit}")
    data, _ = read_shards(config.source)
    count = len(data["reward"])
    chosen = np.sort(np.random.default_rng(config.seed).permutation(count)[: int(round(config.share * count))])
    chosen = chosen[: config.limit]
    settings = {"relabelled_from": str(config.source), "share": config.share, "seed": config.seed,
                "sim": asdict(config.sim), "oracle": asdict(config.oracle)}
    with FolderLock(config.out):
        writer = _open_writer(config.out, {**settings, FINGERPRINT: settings_fingerprint(settings)})
        _relabel_into(writer, config, data, chosen, progress)
    return writer


def _relabel_into(writer: ShardWriter, config: RelabelConfig, data: dict, chosen: np.ndarray, progress: bool) -> None:
    done = writer.episodes
    todo = [int(i) for i in chosen if int(i) not in done]  # a relabel "episode" is the source index
    env = GarmentEnv(config.sim, device=config.device)
    policy = OraclePolicy(config.oracle)
    main = main_line(data)
    bar = _Progress(len(chosen), len(chosen) - len(todo), enabled=progress)
    start, rewards = time.perf_counter(), []
    try:
        for first in range(0, len(todo), config.batch_size):
            indices = todo[first : first + config.batch_size]
            records = _relabel_batch(env, policy, data, indices, main)
            writer.write(concatenate(records))
            rewards += [float(r["reward"]) for r in records]
            bar.update(len(chosen) - len(todo) + first + len(indices), float(np.mean(rewards)),
                       len(rewards) / max(time.perf_counter() - start, 1e-9))
    finally:
        bar.close()


def _relabel_batch(env: GarmentEnv, policy: OraclePolicy, data: dict, indices: Sequence[int], main: np.ndarray) -> list[dict]:
    garments = [int(data["garment_id"][i]) for i in indices]
    seeds = [int(data["seed"][i]) for i in indices]
    steps = [int(data["step"][i]) for i in indices]
    observations = env.reset(garments, seed=seeds)
    for k in range(max(steps)):
        actions = []
        for b, i in enumerate(indices):
            if k < steps[b]:
                j = _transition_of(data, int(data["episode"][i]), k, main)
                actions.append(Action(list(Primitive)[int(data["primitive"][j])], tuple(data["p1"][j]), tuple(data["p2"][j])))
            else:
                actions.append(Action("done"))  # its state is reached: it holds still
        observations, _, _, _ = env.step(actions)
        env.done[:] = False
    coverage_before = env.coverage.copy()
    policy.reset(env)
    actions = policy.act(observations)
    next_observations, rewards, coverage_after, _ = env.step(actions)
    return [
        transition_record(
            observations[b], actions[b], coverage_before[b], coverage_after[b], rewards[b], policy.source,
            "oracle-relabel", garments[b], seeds[b], steps[b], i,
        )
        for b, i in enumerate(indices)
    ]


def main_line(data: dict) -> np.ndarray:
    """``(N,)`` bool: the transitions of a dataset that its episodes took, not a branching
    collection's alternatives (policy ``"<name>+branch"``)."""
    return ~np.char.endswith(np.asarray(data["policy"]).astype(str), BRANCH_SUFFIX)


def _transition_of(data: dict, episode: int, step: int, main: np.ndarray) -> int:
    """The index of an episode's step on its own line (``main``: :func:`main_line`)."""
    hits = np.nonzero((data["episode"] == episode) & (data["step"] == step) & main)[0]
    if len(hits) != 1:
        raise ValueError(f"the source holds {len(hits)} transitions for episode {episode}, step {step}; it cannot be replayed")
    return int(hits[0])
