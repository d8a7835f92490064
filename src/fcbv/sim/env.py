"""The garment-smoothing environment: reset to a crumpled garment, step bimanual actions.

``GarmentEnv`` simulates B environments in one batched :class:`~fcbv.sim.cloth.ClothSim`:

>>> env = GarmentEnv(SimConfig(), device="cpu")
>>> obs = env.reset(garment_id=460, seed=0)                      # one environment
>>> obs, reward, coverage, info = env.step(Action("fling", (60, 50), (130, 50)))
>>> obs_list = env.reset(garment_id=[0, 1, 2], seed=[0, 0, 0])   # three, batched

An action is ``(primitive, p1, p2)`` with ``p1, p2`` continuous pixel coordinates ``(u, v)`` of
the observation image. It grasps at its own 3D points where it carries them
(:attr:`~fcbv.vocabulary.Action.points`); otherwise its pixels are ray-cast back to the garment
(grasps) or the table (PickPlace's place point) in 3D.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence, Union

import numpy as np

from fcbv.config import REPO_ROOT, dataclass_yaml
from fcbv.io import atomic_write_bytes
from fcbv.sim import primitives as prim
from fcbv.sim.batch import GarmentBatch
from fcbv.sim.camera import Camera, CameraConfig, EnvScene, Observation, RenderedImages
from fcbv.sim.cloth import ClothConfig, ClothSim
from fcbv.sim.coverage import CoverageConfig, coverage, reward
from fcbv.sim.crumple import CrumpleConfig, crumple
from fcbv.sim.garments import Garment, GarmentConfig, GarmentRegistry
from fcbv.sim.primitives import PrimitiveConfig
from fcbv.vocabulary import Action, Primitive


@dataclass
class SimConfig:
    """Everything the environment needs; ``configs/sim/default.yaml`` holds the same numbers."""

    garments: GarmentConfig = field(default_factory=GarmentConfig)
    cloth: ClothConfig = field(default_factory=ClothConfig)
    camera: CameraConfig = field(default_factory=CameraConfig)
    coverage: CoverageConfig = field(default_factory=CoverageConfig)
    primitives: PrimitiveConfig = field(default_factory=PrimitiveConfig)
    crumple: CrumpleConfig = field(default_factory=CrumpleConfig)


def default_sim_yaml() -> str:
    """``SimConfig()`` as commented YAML: the text of ``configs/sim/default.yaml``."""
    header = (
        "# Every SimConfig field with its default (generated from the dataclasses; do not edit by hand:\n"
        "#   python -c \"from fcbv.sim.env import write_default_sim_yaml; write_default_sim_yaml()\").\n"
        "# Use it as a template: fcbv demo --config my.yaml, or override one field with\n"
        "#   --sim.cloth.substeps 8\n"
    )
    return header + dataclass_yaml(SimConfig())


def load_sim_config(path: str | Path, block: str | None = "sim") -> SimConfig:
    """The :class:`SimConfig` a YAML file holds, over the defaults and checked as the CLI checks
    it: the file's ``block`` mapping (an evaluation or collection config's ``sim:``; none there:
    the defaults), or with ``block=None`` the whole file (``configs/sim/*.yaml``). So a script
    runs with the simulator settings of a config, e.g. the CPU table's
    (``configs/eval/cpu.yaml``), instead of a copy of their numbers."""
    import yaml
    from jsonargparse import ArgumentParser

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such simulator config")
    settings = yaml.safe_load(path.read_text()) or {}
    if block is not None and isinstance(settings, dict):
        settings = settings.get(block) or {}
    if not isinstance(settings, dict):
        raise ValueError(f"{path}: {'the file' if block is None else repr(block)} is not a mapping of simulator settings")
    parser = ArgumentParser(exit_on_error=False)
    parser.add_argument("--sim", type=SimConfig)
    try:
        cfg = parser.parse_object({"sim": settings})
    except Exception as error:  # jsonargparse's parse errors name the bad key
        raise ValueError(f"{path}: {error}") from None
    instantiate = getattr(parser, "instantiate", None) or parser.instantiate_classes
    return instantiate(cfg).sim


def write_default_sim_yaml(path: str | Path = REPO_ROOT / "configs" / "sim" / "default.yaml") -> Path:
    """Write :func:`default_sim_yaml` to ``path`` (whole or not at all)."""
    path = Path(path)
    text = default_sim_yaml().encode()
    atomic_write_bytes(path, lambda f: f.write(text))
    return path


GarmentSpec = Union[int, Garment]


class GarmentEnv:
    """Batched garment-smoothing environment on one Warp device.

    Args:
        config: Simulator, camera, coverage, primitive and crumpling parameters.
        device: ``"cpu"`` or ``"cuda:0"``.
        registry: Garment registry (default: built from ``config.garments``).
    """

    def __init__(self, config: SimConfig | None = None, device: str = "cpu", registry: GarmentRegistry | None = None) -> None:
        self.config = config or SimConfig()
        self.device = device
        self.registry = registry or GarmentRegistry(self.config.garments)
        self.camera = Camera(self.config.camera, device=device)
        self.sim: ClothSim | None = None
        self.batch: GarmentBatch | None = None
        self._rng: list[np.random.Generator] = []
        self.coverage: np.ndarray = np.zeros(0)
        self.done: np.ndarray = np.zeros(0, dtype=bool)
        self.steps: np.ndarray = np.zeros(0, dtype=np.int64)
        self.seeds: list[int] = []
        self._scenes: dict = {}  # the ray-casting scenes of one state (scene())
        self._positions: np.ndarray | None = None  # that state's particle positions on the host, (P, 3)
        self._scenes_of: tuple = ()  # that state: (simulator, its moves)

    @property
    def num_envs(self) -> int:
        return 0 if self.batch is None else self.batch.num_envs

    # ------------------------------------------------------------------ reset
    def reset(
        self,
        garment_id: GarmentSpec | Sequence[GarmentSpec],
        seed: int | Sequence[int] = 0,
        crumpled: bool = True,
        positions: Sequence[np.ndarray] | None = None,
    ) -> Observation | list[Observation]:
        """Start new episodes: one per garment (an id of the registry or a :class:`Garment`).

        Each environment starts from a reproducible crumpled state drawn from its ``seed``
        (``crumpled=False``: the flat rest state), or, given ``positions``, from those particle
        positions, one ``(n_b, 3)`` array per environment (a state read with
        :meth:`garment_positions` right after a reset: the crumple ends at rest with open
        grippers, so its positions are the whole state). The seed still seeds the episode's
        own random draws. Returns one observation for a scalar ``garment_id``, else a list.
        """
        single = not isinstance(garment_id, (list, tuple, np.ndarray))
        specs = [garment_id] if single else list(garment_id)
        seeds = [seed] * len(specs) if isinstance(seed, (int, np.integer)) else list(seed)
        if len(seeds) != len(specs):
            raise ValueError(f"got {len(specs)} garments but {len(seeds)} seeds")
        garments = [s if isinstance(s, Garment) else self.registry[int(s)] for s in specs]
        batch = GarmentBatch.from_garments(garments)
        if self.sim is None or not _same_garments(self.batch, batch):
            self.batch = batch
            self._single_batches = [GarmentBatch.from_garments([g]) for g in garments]
            self.sim = ClothSim(batch, self.config.cloth, device=self.device)
        self.sim.reset(None if positions is None else self._joined_positions(positions))
        self.seeds = [int(s) for s in seeds]
        self._rng = [np.random.default_rng([int(s), 1]) for s in seeds]
        if positions is None and crumpled:
            crumple(self.sim, [np.random.default_rng([int(s), 0]) for s in seeds], self.config.crumple, self.config.primitives)
        self.coverage = self.current_coverage()
        self.done = np.zeros(self.num_envs, dtype=bool)
        self.steps = np.zeros(self.num_envs, dtype=np.int64)
        observations = self.observe()
        return observations[0] if single else observations

    def garment_positions(self) -> list[np.ndarray]:
        """Each environment's particle positions, ``(n_b, 3)`` float32 (host copies)."""
        return self.batch.split(self.sim.positions())

    def _joined_positions(self, positions: Sequence[np.ndarray]) -> np.ndarray:
        if len(positions) != self.num_envs:
            raise ValueError(f"got {self.num_envs} garments but {len(positions)} position arrays")
        arrays = []
        for b, q in enumerate(positions):
            q = np.asarray(q, dtype=np.float32)
            count = self.batch.vertex_start[b + 1] - self.batch.vertex_start[b]
            if q.shape != (count, 3):
                raise ValueError(f"positions[{b}] must have shape ({count}, 3) for garment {self.batch.garments[b].name!r}, got {q.shape}")
            if not np.isfinite(q).all():
                raise ValueError(f"positions[{b}] holds non-finite values")
            arrays.append(q)
        return np.concatenate(arrays)

    # ------------------------------------------------------------------- step
    def step(self, action: Action | Sequence[Action], on_frame: Callable[["GarmentEnv"], None] | None = None):
        """Execute one action per environment; ``on_frame(env)`` runs after every simulated frame
        (rendering a video with :meth:`render`, say).

        An action grasps at its :attr:`~fcbv.vocabulary.Action.points` where it carries them; for
        an action without points the camera ray through each pixel finds the garment point it
        sees (each environment cast on its own, see :meth:`raycast_each`). Rays are cast only
        for the actions without points.

        Returns ``(observation, reward, coverage, info)`` for a single action, else lists of
        observations and ``(B,)`` arrays of rewards and coverages plus one info dict per
        environment. ``info`` holds the action, ``coverage_before``, ``grasp_points`` (``(2, 3)``
        metres: the action's points, or the ray-cast points behind ``p1`` and ``p2``, the table
        point where a ray misses the garment; a PickPlace given its points shows its place point
        second), ``place_point`` (``(3,)``: PickPlace's target, its second point at z = 0 or the
        table point under ``p2``), ``grasp_hit`` (whether each grasp point is on the garment: its
        ray hit the garment, or a given point lies within ``grasp_radius`` of a particle),
        ``grasped`` (particles held per gripper; a grasp that holds none makes the action do
        nothing), ``done`` and ``steps``.
        """
        self._require_reset()
        single = isinstance(action, Action)
        actions = [action] if single else list(action)
        self._check_one_action_per_env(actions)
        actions = [a if isinstance(a, Action) else Action(**a) for a in actions]
        pixels = _action_pixels(actions)
        self.camera.validate_pixels(pixels)
        grasp_points, grasp_hit, place_points = self._action_points(actions, pixels)
        scripts = []
        for env, a in enumerate(actions):
            if a.primitive is Primitive.DONE or self.done[env]:
                scripts.append(None)
                continue
            ctx = prim.ScriptContext(self.sim, env)
            p1, p2 = grasp_points[env, 0], grasp_points[env, 1]
            if a.primitive is Primitive.PICK_PLACE:
                p2 = place_points[env]
            scripts.append(prim.SCRIPTS[a.primitive](ctx, p1, p2, self.config.primitives))
        before = self.coverage.copy()
        hook = None if on_frame is None else (lambda sim: on_frame(self))
        result = prim.execute(self.sim, scripts, self.config.primitives, on_frame=hook)
        after = self.current_coverage()
        rewards = reward(before, after, self.config.coverage.reward_alpha)
        acted = np.array([s is not None for s in scripts])
        self.steps = self.steps + acted
        self.done = self.done | np.array([a.primitive is Primitive.DONE for a in actions])
        self.coverage = after
        observations = self.observe()
        infos = [
            {
                "action": a.to_dict(),
                "coverage_before": float(before[b]),
                "grasp_points": grasp_points[b].tolist(),
                "place_point": place_points[b].tolist(),
                "grasped": result["grasped"][b].tolist(),
                "grasp_hit": grasp_hit[b].tolist(),
                "done": bool(self.done[b]),
                "steps": int(self.steps[b]),
                "garment": self.batch.garments[b].name,
                "seed": self.seeds[b],
            }
            for b, a in enumerate(actions)
        ]
        if single:
            return observations[0], float(rewards[0]), float(after[0]), infos[0]
        return observations, rewards, after, infos

    def action_points(self, actions: Sequence[Action]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Where each environment's action grasps and places in the current state: grasp points
        ``(B, 2, 3)`` float32, whether each is on the garment ``(B, 2)`` and PickPlace's place
        points ``(B, 3)`` (see :meth:`step`'s ``info``). An action's own points are taken as
        they are; only the environments whose action has none are ray-cast."""
        self._require_reset()
        self._check_one_action_per_env(actions)
        return self._action_points(actions, _action_pixels(actions))

    def _check_one_action_per_env(self, actions: Sequence) -> None:
        """A ``ValueError`` unless there is one action per environment."""
        if len(actions) != self.num_envs:
            raise ValueError(f"need one action per environment ({self.num_envs}), got {len(actions)}")

    def _action_points(self, actions: Sequence[Action], pixels: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`action_points` of ``actions`` already checked against the batch, given their
        pixels ``(B, 2, 2)``."""
        grasp_points = np.zeros((self.num_envs, 2, 3), np.float32)
        grasp_hit = np.zeros((self.num_envs, 2), bool)
        place_points = self.table_points(pixels[:, 1])
        cast = [b for b, a in enumerate(actions) if a.points is None]
        if cast:
            grasp_points[cast], grasp_hit[cast] = self.raycast_each(pixels, envs=cast)
        given = [b for b, a in enumerate(actions) if a.points is not None]
        positions = self._state_positions() if given else None
        for b in given:
            first, second = actions[b].points
            pick_place = actions[b].primitive is Primitive.PICK_PLACE
            if pick_place and second is not None:
                place_points[b] = (second[0], second[1], 0.0)
            grasp_points[b] = (first, place_points[b] if pick_place else second)
            q = positions[self.batch.env_slice(b)]
            near = np.linalg.norm(q[None] - grasp_points[b][:, None], axis=-1).min(axis=1)
            grasp_hit[b] = near <= self.config.primitives.grasp_radius
            if pick_place:
                grasp_hit[b, 1] = False  # a place target on the table, not a grasp
        return grasp_points, grasp_hit, place_points

    # ------------------------------------------------------------- readouts
    def observe(self) -> list[Observation]:
        self._require_reset()
        return self.camera.observe(self.batch, self.sim.particle_q, self._rng, scene=self.scene())

    def render(self) -> RenderedImages:
        """The camera's images of every environment now (no point cloud, no random draws, so a
        video rendered between frames leaves the episode as it would be without)."""
        self._require_reset()
        return self.camera.render(self.batch, self.sim.particle_q, scene=self.scene())

    def raycast(self, pixels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Garment points behind pixels ``(B, K, 2)`` of every environment, all cast into the
        batch's one :meth:`scene` (the observation's): points ``(B, K, 3)`` and hit ``(B, K)``,
        as :meth:`~fcbv.sim.camera.Camera.raycast_pixels`."""
        self._require_reset()
        return self.camera.raycast_pixels(self.batch, self.sim.particle_q, pixels, scene=self.scene())

    def scene(self, env: int | None = None) -> EnvScene:
        """The camera's ray-casting scene of the current state: every environment in one mesh
        (``env`` None: what observations, renders and :meth:`raycast` cast into), or environment
        ``env`` alone (:meth:`raycast_each`). Each is built at most once per state: the scenes
        are kept until the cloth moves (a step's frames, a reset), so the observation, a
        policy's look at the same state (the oracle's) and the step's ray casts share them."""
        self._require_reset()
        if env not in self._state_cache():
            if env is None:
                self._scenes[env] = self.camera.scene(self.batch, self.sim.particle_q)
            else:
                positions = self._state_positions()[self.batch.env_slice(env)]
                self._scenes[env] = self.camera.scene(self._single_batches[env], positions)
        return self._scenes[env]

    def _state_cache(self) -> dict:
        """The scenes of the current state, after forgetting those (and the host positions) of
        an earlier one: the cloth moved, or the environment was reset onto another simulator."""
        if not (self._scenes_of and self._scenes_of[0] is self.sim and self._scenes_of[1] == self.sim.moves):
            self._scenes, self._positions, self._scenes_of = {}, None, (self.sim, self.sim.moves)
        return self._scenes

    def _state_positions(self) -> np.ndarray:
        """The current particle positions ``(P, 3)`` on the host, copied from the simulator once
        per state (a step's ray casts read them once per environment); read-only."""
        self._state_cache()
        if self._positions is None:
            self._positions = self.sim.positions()
            self._positions.setflags(write=False)
        return self._positions

    def raycast_each(self, pixels: np.ndarray, envs: Sequence[int] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Grasp points behind pixels ``(B, K, 2)``, each environment cast on its own: points
        ``(E, K, 3)`` and hit ``(E, K)`` of the environments ``envs`` (default: all ``B``).

        The batched camera shifts every environment to its own place in one shared mesh, so a
        hit point carries float32 round-off that depends on the environment's slot in the batch;
        cloth amplifies any such difference. Casting each environment alone (in its own
        :meth:`scene`) keeps an action's outcome independent of its batch, so a recorded episode
        replays exactly.
        """
        self._require_reset()
        envs = range(self.num_envs) if envs is None else list(envs)
        pixels = np.asarray(pixels, np.float64)
        if pixels.ndim != 3 or pixels.shape[::2] != (self.num_envs, 2):
            raise ValueError(f"pixels must have shape ({self.num_envs}, K, 2), got {pixels.shape}")
        positions = self._state_positions()
        points, hits = [], []
        for b in envs:
            p, h = self.camera.raycast_pixels(self._single_batches[b], positions[self.batch.env_slice(b)], pixels[b : b + 1],
                                              scene=self.scene(b))
            points.append(p[0])
            hits.append(h[0])
        count = pixels.shape[1]
        if not points:
            return np.zeros((0, count, 3), np.float32), np.zeros((0, count), bool)
        return np.stack(points), np.stack(hits)

    def current_coverage(self) -> np.ndarray:
        self._require_reset()
        return coverage(self.batch, self.sim.particle_q, self.config.coverage, device=self.device)

    def table_points(self, pixels: np.ndarray) -> np.ndarray:
        """Points of the table plane under pixels ``(B, 2)`` -> ``(B, 3)`` (PickPlace targets)."""
        self.camera.validate_pixels(np.asarray(pixels, np.float64)[:, None, :])
        origins, directions = self.camera.pixel_rays(pixels)
        t = -origins[:, 2] / directions[:, 2]
        return (origins + directions * t[:, None]).astype(np.float32)

    def _require_reset(self) -> None:
        if self.sim is None:
            raise RuntimeError("call GarmentEnv.reset(...) before stepping or observing")


def _action_pixels(actions: Sequence[Action]) -> np.ndarray:
    """The actions' ``p1`` and ``p2`` as ``(B, 2, 2)`` float64 pixels."""
    return np.array([[a.p1, a.p2] for a in actions], dtype=np.float64)


def _same_garments(a: GarmentBatch | None, b: GarmentBatch) -> bool:
    return a is not None and len(a.garments) == len(b.garments) and all(x is y for x, y in zip(a.garments, b.garments))
