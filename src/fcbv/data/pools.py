"""Deformation pools: up to 31 simulated states per garment (paper) for feature pre-training.

What is stored is what is cheap: the particle positions of each state, one ``.npz`` per garment
(``(S, V, 3)`` float32, about 1 MB for 31 states of a 3k-vertex top) plus a manifest. Point
clouds are rendered on load with the camera, and every point carries the garment's canonical
coordinates interpolated on the triangle it lies on, so two observations of the same garment,
or of two garments, are matched point to point through them.

State 0 is the flat garment; state k > 0 is the crumple of seed k followed by ``random_actions``
random primitives, so a pool mixes crumpled and partly smoothed configurations. With
``crumpled: false`` state k is the flat garment after ``random_actions`` random primitives: milder
deformations. With ``chain: true`` (and ``crumpled: false``) state k is state k - 1 after
``random_actions`` random primitives: a self-play trajectory from the flat garment, as
UniGarmentManip's deformation sequences, so neighbouring states differ by one action and far
apart ones by many (the pre-trainer's curricula draw pairs by their distance along it,
``state_gap``, and by their index in it, the number of actions from flat, ``deformation_level``).
``actions.primitive_weights`` sets the mix of random primitives (e.g. drags only: no flips).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from fcbv.policy.base import run_steps
from fcbv.policy.exploration import RandomPolicy, RandomPolicyConfig
from fcbv.data.shards import ShardError, atomic_write_bytes, sha256_of
from fcbv.sim.batch import GarmentBatch
from fcbv.sim.camera import Observation
from fcbv.sim.env import GarmentEnv, SimConfig

POOL_MANIFEST = "pool.json"


@dataclass
class PoolConfig:
    out: str = "data/pools/train"
    split: str = "train"  # garments of this split (train pool / unseen test pool)
    garments: int | None = None  # first this many garments of the split (None: all)
    states: int = 31  # paper: up to 31 states per instance
    random_actions: int = 1  # our choice: random primitives after each crumple
    crumpled: bool = True  # False: states are the flat garment after random_actions random primitives (mild deformations)
    chain: bool = False  # True (needs crumpled: false): state k continues from state k - 1 (a trajectory from flat)
    batch_size: int = 8  # garments simulated together
    seed: int = 0
    device: str = "cpu"
    actions: RandomPolicyConfig = field(default_factory=RandomPolicyConfig)  # the random primitives' mix
    sim: SimConfig = field(default_factory=SimConfig)

    def __post_init__(self) -> None:
        if self.states < 1:
            raise ValueError(f"states must be >= 1, got {self.states}")
        if self.chain and self.crumpled:
            raise ValueError("chain: true starts from the flat garment and never crumples: set crumpled: false")


def build_pools(config: PoolConfig, progress: bool = True) -> dict:
    """Simulate and store the pool; garments already in the manifest are skipped (resumable)."""
    root = Path(config.out)
    root.mkdir(parents=True, exist_ok=True)
    manifest = _read_or_new_manifest(root, config)
    env = GarmentEnv(config.sim, device=config.device)
    ids = list(env.registry.train_ids if config.split == "train" else env.registry.unseen_ids)
    ids = ids[: config.garments] if config.garments is not None else ids
    todo = [g for g in ids if str(g) not in manifest["garments"]]
    policy = RandomPolicy(config.seed, config.actions)
    for start in range(0, len(todo), config.batch_size):
        chunk = todo[start : start + config.batch_size]
        states = [[] for _ in chunk]
        env.reset(chunk, seed=0, crumpled=False)
        for b in range(len(chunk)):
            states[b].append(env.sim.positions()[env.batch.env_slice(b)])
        observations = env.observe() if config.chain else None
        for k in range(1, config.states):
            if not config.chain:
                observations = env.reset(chunk, seed=[config.seed * 100003 + k] * len(chunk), crumpled=config.crumpled)
            for step in run_steps(env, policy, observations, config.random_actions):
                observations = step.next_observations
            q = env.sim.positions()
            for b in range(len(chunk)):
                states[b].append(q[env.batch.env_slice(b)])
        for b, garment_id in enumerate(chunk):
            name = f"garment-{garment_id:03d}.npz"
            positions = np.stack(states[b]).astype(np.float32)
            atomic_write_bytes(root / name, lambda f: np.savez(f, positions=positions))
            manifest["garments"][str(garment_id)] = {"file": name, "states": len(positions), "sha256": sha256_of(root / name)}
        atomic_write_bytes(root / POOL_MANIFEST, lambda f: f.write(json.dumps(manifest, indent=1).encode()))
        if progress:
            print(f"{root}: {len(manifest['garments'])} / {len(ids)} garments", flush=True)
    held = len(manifest["garments"])
    if manifest.get("front_share", {}).get("garments") != held:  # new garments, or a pool older than the statistic
        shares = front_share_by_state(DeformationPool(root, env), config.batch_size, config.seed)
        manifest["front_share"] = {"garments": held, "by_state": [round(float(s), 4) for s in shares]}
        atomic_write_bytes(root / POOL_MANIFEST, lambda f: f.write(json.dumps(manifest, indent=1).encode()))
    return manifest


def interrupted_message(config: PoolConfig) -> str:
    """One line for a pool build stopped by Ctrl-C: the garments its folder holds (each written
    whole before the manifest names it), and how to go on."""
    try:
        held = len(json.loads((Path(config.out) / POOL_MANIFEST).read_text())["garments"])
    except (OSError, ValueError, KeyError, TypeError):
        held = 0
    return f"fcbv data pools: interrupted; {config.out} holds {held} finished garments; run the same command again to resume"


def _read_or_new_manifest(root: Path, config: PoolConfig) -> dict:
    settings = {"split": config.split, "states": config.states, "random_actions": config.random_actions, "seed": config.seed}
    if not config.crumpled:  # pools written before this setting existed stay readable
        settings["crumpled"] = False
    if config.chain:
        settings["chain"] = True
    if config.actions != RandomPolicyConfig():  # pools written before this setting existed stay readable
        settings["primitive_weights"] = list(config.actions.primitive_weights)
    path = root / POOL_MANIFEST
    if not path.exists():
        return {"settings": settings, "garments": {}}
    manifest = json.loads(path.read_text())
    if manifest["settings"] != settings:
        raise ShardError(f"{path}: written with other settings {manifest['settings']}; use a new folder")
    return manifest


class DeformationPool:
    """Read access to a pool: states of garments and their rendered observations.

    Args:
        root: A folder written by :func:`build_pools`.
        env: The environment whose registry, camera and simulator config render the states.
    """

    def __init__(self, root: str | Path, env: GarmentEnv) -> None:
        self.root = Path(root)
        path = self.root / POOL_MANIFEST
        if not path.exists():
            raise ShardError(f"{path}: no pool manifest; build the pool with fcbv data pools")
        self.manifest = json.loads(path.read_text())
        self.env = env
        self.garment_ids = sorted(int(g) for g in self.manifest["garments"])

    def num_states(self, garment_id: int) -> int:
        return int(self.manifest["garments"][str(garment_id)]["states"])

    def positions(self, garment_id: int) -> np.ndarray:
        """All states of a garment, ``(S, V, 3)``, checked against the manifest."""
        entry = self.manifest["garments"].get(str(garment_id))
        if entry is None:
            raise KeyError(f"garment {garment_id} is not in the pool at {self.root}")
        path = self.root / entry["file"]
        if sha256_of(path) != entry["sha256"]:
            raise ShardError(f"{path}: corrupted (sha256 differs from the pool manifest)")
        with np.load(path) as data:
            return data["positions"]

    def observe(self, pairs: Sequence[tuple[int, int]], rng: np.random.Generator) -> list[Observation]:
        """Render ``(garment_id, state)`` pairs in one batched camera pass; every observation
        carries per-point canonical coordinates."""
        garments = [self.env.registry[g] for g, _ in pairs]
        batch = GarmentBatch.from_garments(garments)
        q = np.concatenate([self.positions(g)[k] for g, k in pairs])
        return self.env.camera.observe(batch, q, [np.random.default_rng(rng.integers(1 << 62)) for _ in pairs])


def front_share_by_state(pool: "DeformationPool", batch_size: int = 8, seed: int = 0) -> np.ndarray:
    """How much of the outside front a pool shows, state by state: for state index ``k``, the
    share of the camera's points that lie on the garment's front layer (canonical side > 0),
    averaged over the pool's garments. A flat top shows ~0.95 front; a state whose top has
    flipped over shows its back, so a chain's shares say how often its actions flip the garment.

    Args:
        pool: The pool to render (one observation per garment and state, drawn with ``seed``).
        batch_size: Observations rendered in one camera pass.

    Returns:
        Shape ``(S,)`` for states ``0 .. S - 1``, with ``S`` the fewest states of any garment.
    """
    states = min(pool.num_states(g) for g in pool.garment_ids)
    pairs = [(g, k) for g in pool.garment_ids for k in range(states)]
    rng = np.random.default_rng(seed)
    shares = np.empty(len(pairs))
    for start in range(0, len(pairs), batch_size):
        chunk = pairs[start : start + batch_size]
        for i, obs in enumerate(pool.observe(chunk, rng)):
            shares[start + i] = np.mean(obs.canonical[:, 2] > 0)
    return shares.reshape(len(pool.garment_ids), states).mean(axis=0)


def match_by_canonical(a: np.ndarray, b: np.ndarray, side_weight: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """For every point of cloud A, the point of cloud B nearest in canonical coordinates
    ``(u, v, side)``, and that canonical distance. ``a`` ``(N, 3)``, ``b`` ``(M, 3)``.
    ``side_weight`` scales the front/back axis (1: a front point never matches a back one
    closer than across the whole garment)."""
    from scipy.spatial import cKDTree

    scale = np.array([1.0, 1.0, side_weight], dtype=np.float64)
    distance, index = cKDTree(b * scale).query(a * scale)
    return index, distance
