"""Batched cloth simulator on Warp: small-step XPBD with particle self-collision and grippers.

The model follows what FleX did for the paper (particles joined by stretch and bending distance
constraints, particle-particle self-collision with a contact distance, a frictional ground) and
is written as plain Warp kernels (:mod:`fcbv.sim.kernels`) so that one code path runs on
``device="cpu"`` and ``"cuda:0"``. B garments share one model; a frame of substeps is recorded as
a CUDA graph on the GPU. See docs/simulator.md for the parameters and their reasons.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
import numpy as np
import warp as wp

from fcbv.config import check_ranges
from fcbv.sim import kernels
from fcbv.sim.batch import GarmentBatch
from fcbv.sim.kernels import FREE, FROZEN

log = logging.getLogger(__name__)

#: Number of grippers per environment (the two arms).
GRIPPERS_PER_ENV = 2


class SimulationError(RuntimeError):
    """The cloth state became invalid (NaN, exploding); the message names the garments."""


@dataclass
class ClothConfig:
    """Physical and numerical parameters of the cloth model (see docs/simulator.md)."""

    fps: int = 60  # our choice: frame rate at which grippers get new targets and states are checked
    substeps: int = 16  # our choice: 960 Hz; a particle at the 8 m/s speed cap moves < the 1.6 cm contact distance per substep
    iterations: int = 1  # our choice: small steps beat iterations (Macklin et al. 2019)
    gravity: float = -9.81  # m/s^2 along z
    areal_density: float = 0.2  # kg/m^2 per layer; our choice, a cotton jersey t-shirt
    stretch_compliance: float = 1.0e-8  # m/N; our choice, near-inextensible like FleX's stretch stiffness 1
    bend_compliance: float = 0.5  # m/N on the opposite-vertex distance at bend_reference_edge; our choice, floppy jersey
    bend_reference_edge: float = 0.02  # m; compliance scales with (mean edge / this)^2 so folds behave alike at any resolution
    relaxation: float = 1.5  # our choice: over-relaxation of the Jacobi average
    velocity_damping: float = 0.5  # 1/s, our choice: velocity decays as exp(-damping t)
    air_drag: float = 0.35  # kg/m^3 = rho_air * C_d / 2 per layer; our choice: 1.2 * 1.2 / 2, halved for two stacked layers
    max_speed: float = 8.0  # m/s; our choice, clamps particle speed (FleX's maxSpeed)
    contact_distance_ratio: float = 0.8  # self-contact distance / mean edge length; > 1/sqrt(3) so no particle slips through a triangle; equals GarmentConfig.layer_gap_ratio
    self_friction: float = 0.5  # our choice: cloth-on-cloth friction coefficient
    table_thickness: float = 0.004  # m; our choice: particles rest this high above the table plane z = 0
    table_static_friction: float = 0.8  # our choice: cotton on a wooden table
    table_kinetic_friction: float = 0.6  # our choice
    position_bound: float = 20.0  # m from the origin; a particle beyond is an explosion
    max_strain: float = 4.0  # an edge longer than this times its rest length is an explosion
    contact_margin_ratio: float = 0.5  # our choice: contact lists search this fraction of the contact distance beyond it
    contact_list_interval: int = 4  # our choice: substeps between contact-list rebuilds (Verlet list)
    contact_capacity: int = 32  # our choice: candidate contacts kept per particle
    tether_slack: float = 1.0  # long-range attachments may stretch to this times the rest geodesic distance
    hash_grid_dim: int = 32  # our choice: buckets per axis of the hash grid (it wraps, so small is fine on CPU)
    use_cuda_graph: bool = True  # record a frame's substeps as a CUDA graph on GPU devices

    def __post_init__(self) -> None:
        check_ranges(
            self,
            fps=">=1",
            substeps=">=1",
            iterations=">=1",
            areal_density=">0",
            stretch_compliance=">=0",
            bend_compliance=">=0",
            bend_reference_edge=">0",
            relaxation=">0",
            velocity_damping=">=0",
            air_drag=">=0",
            max_speed=">0",
            self_friction=">=0",
            table_thickness=">=0",
            table_static_friction=">=0",
            table_kinetic_friction=">=0",
            position_bound=">0",
            max_strain=">1",
            contact_margin_ratio=">=0",
            contact_list_interval=">=1",
            contact_capacity=">=1",
            tether_slack=">=1",
            hash_grid_dim=">=1",
        )
        if not self.contact_distance_ratio > 3**-0.5:  # also rejects nan
            raise ValueError(
                "ClothConfig.contact_distance_ratio must exceed 1/sqrt(3) (~0.577) or particles pass "
                f"through triangles, got {self.contact_distance_ratio}"
            )

    @property
    def frame_dt(self) -> float:
        return 1.0 / self.fps

    @property
    def substep_dt(self) -> float:
        return self.frame_dt / self.substeps


@dataclass(frozen=True)
class ClothTopology:
    """Constraints of a batch, built once in numpy.

    Attributes:
        pairs: Particle pairs of the distance constraints, ``(C, 2)`` int32 (stretch, then bending).
        rest_length: ``(C,)`` float32.
        compliance: ``(C,)`` float32.
        num_stretch: Number of stretch constraints at the front of ``pairs``.
        inv_mass: ``(P,)`` float32 lumped inverse masses.
        ring_start: ``(P + 1,)`` int32 CSR offsets of the one-ring neighbours.
        ring_neighbors: ``(R,)`` int32.
        contact_distance: ``(B,)`` float32 self-contact distance per environment.
    """

    pairs: np.ndarray
    rest_length: np.ndarray
    compliance: np.ndarray
    num_stretch: int
    inv_mass: np.ndarray
    ring_start: np.ndarray
    ring_neighbors: np.ndarray
    contact_distance: np.ndarray


def stretch_and_bend_pairs(faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Edges of a triangle mesh and, for every edge shared by two triangles, the two vertices
    opposite it (the bending pair, as FleX and many PBD cloth models use).

    Args:
        faces: ``(F, 3)`` integer triangles.

    Returns:
        ``(edges (E, 2), bend_pairs (E_b, 2))`` int64, rows sorted.
    """
    corner_edges = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    opposite = np.concatenate([faces[:, 2], faces[:, 0], faces[:, 1]])
    corner_edges = np.sort(corner_edges, axis=1)
    edges, inverse = np.unique(corner_edges, axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    order = np.argsort(inverse, kind="stable")
    sorted_edge = inverse[order]
    # an interior edge appears exactly twice in consecutive positions of the sorted order
    twin = np.nonzero(sorted_edge[1:] == sorted_edge[:-1])[0]
    bend = np.stack([opposite[order[twin]], opposite[order[twin + 1]]], axis=1)
    bend = np.sort(bend, axis=1)
    bend = bend[bend[:, 0] != bend[:, 1]]
    return edges.astype(np.int64), np.unique(bend, axis=0).astype(np.int64)


def lumped_inverse_mass(vertices: np.ndarray, faces: np.ndarray, areal_density: float) -> np.ndarray:
    """A third of each triangle's mass to each of its corners; returns ``(V,)`` inverse masses."""
    a, b, c = vertices[faces[:, 0]], vertices[faces[:, 1]], vertices[faces[:, 2]]
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    mass = np.zeros(len(vertices), dtype=np.float64)
    np.add.at(mass, faces.reshape(-1), np.repeat(area * areal_density / 3.0, 3))
    if np.any(mass <= 0):
        raise ValueError("a vertex belongs to no triangle of non-zero area; drop unreferenced vertices first")
    return (1.0 / mass).astype(np.float32)


def build_topology(batch: GarmentBatch, config: ClothConfig) -> ClothTopology:
    """Stretch and bending constraints, masses, one-rings and contact distances of a batch."""
    rest = batch.rest_positions.astype(np.float64)
    edges, bend = stretch_and_bend_pairs(batch.faces.astype(np.int64))
    pairs = np.concatenate([edges, bend])
    rest_length = np.linalg.norm(rest[pairs[:, 0]] - rest[pairs[:, 1]], axis=1)
    # the one-ring (edge neighbours) is excluded from self-collision: they are closer than the
    # contact distance by construction
    both = np.concatenate([edges, edges[:, ::-1]])
    both = both[np.lexsort((both[:, 1], both[:, 0]))]
    counts = np.bincount(both[:, 0], minlength=batch.num_particles)
    ring_start = np.concatenate([[0], np.cumsum(counts)]).astype(np.int32)
    edge_env = batch.vertex_env[edges[:, 0]]
    edge_len = rest_length[: len(edges)]
    mean_edge = np.bincount(edge_env, weights=edge_len, minlength=batch.num_envs) / np.maximum(
        np.bincount(edge_env, minlength=batch.num_envs), 1
    )
    # a distance spring across a hinge stores ~ k (kappa h^2)^2 per hinge and there are ~ A / h^2
    # hinges, so resolution-independent bending needs k ~ 1 / h^2, i.e. compliance ~ h^2
    bend_scale = (mean_edge / config.bend_reference_edge) ** 2
    compliance = np.concatenate(
        [
            np.full(len(edges), config.stretch_compliance),
            config.bend_compliance * bend_scale[batch.vertex_env[bend[:, 0]]],
        ]
    )
    return ClothTopology(
        pairs=pairs.astype(np.int32),
        rest_length=rest_length.astype(np.float32),
        compliance=compliance.astype(np.float32),
        num_stretch=len(edges),
        inv_mass=lumped_inverse_mass(rest, batch.faces.astype(np.int64), config.areal_density),
        ring_start=ring_start,
        ring_neighbors=both[:, 1].astype(np.int32),
        contact_distance=(config.contact_distance_ratio * mean_edge).astype(np.float32),
    )


class ClothSim:
    """B garments in one Warp model, stepped frame by frame with kinematic two-finger grippers.

    Each environment has two grippers. A gripper *grasps* the particles within a radius of a 3D
    point, keeps their offsets and carries them rigidly along a straight path per frame until it
    *releases* them. Positions of all environments live in one ``(P,)`` array
    (:class:`~fcbv.sim.batch.GarmentBatch` layout).

    Args:
        batch: The garments to simulate.
        config: Cloth parameters.
        device: A Warp device, ``"cpu"`` or ``"cuda:0"``.
    """

    def __init__(self, batch: GarmentBatch, config: ClothConfig | None = None, device: str = "cpu") -> None:
        wp.init()
        self.batch = batch
        self.config = config or ClothConfig()
        self.device = wp.get_device(device)
        self.topology = build_topology(batch, self.config)
        topo, cfg, dev = self.topology, self.config, self.device
        num_grippers = batch.num_envs * GRIPPERS_PER_ENV
        P = batch.num_particles

        self.particle_q = wp.zeros(P, dtype=wp.vec3, device=dev)
        self.particle_q_prev = wp.zeros(P, dtype=wp.vec3, device=dev)
        self.particle_v = wp.zeros(P, dtype=wp.vec3, device=dev)
        self._delta = wp.zeros(P, dtype=wp.vec3, device=dev)
        self._delta_count = wp.zeros(P, dtype=float, device=dev)
        self._inv_mass = wp.array(topo.inv_mass, dtype=float, device=dev)
        self._particle_env = wp.array(batch.vertex_env, dtype=wp.int32, device=dev)
        self._faces = wp.array(batch.faces, dtype=wp.vec3i, device=dev)
        self._pairs = wp.array(topo.pairs, dtype=wp.vec2i, device=dev)
        self._rest_length = wp.array(topo.rest_length, dtype=float, device=dev)
        self._compliance = wp.array(topo.compliance, dtype=float, device=dev)
        self._ring_start = wp.array(topo.ring_start, dtype=wp.int32, device=dev)
        self._ring_neighbors = wp.array(topo.ring_neighbors, dtype=wp.int32, device=dev)
        self._contact_distance = wp.array(topo.contact_distance, dtype=float, device=dev)
        self._grasp_gripper_host = np.full(P, FREE, dtype=np.int32)
        self._grasp_gripper = wp.array(self._grasp_gripper_host, dtype=wp.int32, device=dev)
        self._grasp_offset = wp.zeros(P, dtype=wp.vec3, device=dev)
        self._gripper_host = np.zeros((num_grippers, 3), dtype=np.float32)
        self._gripper_start = wp.zeros(num_grippers, dtype=wp.vec3, device=dev)
        self._gripper_end = wp.zeros(num_grippers, dtype=wp.vec3, device=dev)
        self._env_flags = wp.zeros(batch.num_envs, dtype=wp.int32, device=dev)
        self._env_energy = wp.zeros(batch.num_envs, dtype=float, device=dev)
        self._env_speed = wp.zeros(batch.num_envs, dtype=float, device=dev)
        search_radius = topo.contact_distance * (1.0 + cfg.contact_margin_ratio)
        self._search_radius = wp.array(search_radius, dtype=float, device=dev)
        self._grid = wp.HashGrid(cfg.hash_grid_dim, cfg.hash_grid_dim, cfg.hash_grid_dim, device=dev)
        self._grid_cell = float(search_radius.max())
        self._contact_list = wp.zeros((P, cfg.contact_capacity), dtype=wp.int32, device=dev)
        self._contact_count = wp.zeros(P, dtype=wp.int32, device=dev)
        self._tether_anchor_host = np.full((P, GRIPPERS_PER_ENV), -1, dtype=np.int32)
        self._tether_length_host = np.zeros((P, GRIPPERS_PER_ENV), dtype=np.float32)
        self._tether_anchor = wp.array(self._tether_anchor_host, dtype=wp.int32, device=dev)
        self._tether_length = wp.array(self._tether_length_host, dtype=float, device=dev)
        self._edge_graphs: dict[int, object] = {}
        self._graph = None
        self._frame_commands: list | None = None
        self.time = 0.0
        #: Counts the changes of the particle positions (every reset and frame): what a cache of
        #: anything computed from the positions (the camera's ray-casting scene) is keyed by.
        self.moves = 0
        self.reset()

    # ------------------------------------------------------------------ state
    @property
    def num_envs(self) -> int:
        return self.batch.num_envs

    def rest_state(self) -> np.ndarray:
        """The flat rest state resting on the table, ``(P, 3)``."""
        q = self.batch.rest_positions.copy()
        q[:, 2] += self.config.table_thickness
        return q

    def reset(self, positions: np.ndarray | None = None) -> None:
        """Place every garment at ``positions`` ``(P, 3)`` (default: flat on the table), at rest,
        with all grippers open."""
        q = self.rest_state() if positions is None else np.asarray(positions, dtype=np.float32)
        if q.shape != (self.batch.num_particles, 3):
            raise ValueError(f"positions must have shape ({self.batch.num_particles}, 3), got {q.shape}")
        self.particle_q.assign(q)
        self.particle_q_prev.assign(q)
        self.particle_v.zero_()
        self._grasp_gripper_host[:] = FREE
        self._grasp_gripper.assign(self._grasp_gripper_host)
        self._tether_anchor_host[:] = -1
        self._tether_anchor.assign(self._tether_anchor_host)
        self._gripper_host[:] = 0.0
        self.time = 0.0
        self.moves += 1

    def positions(self) -> np.ndarray:
        """Particle positions of all environments, ``(P, 3)`` float32 (a host copy)."""
        # on a CPU device wp.array.numpy() shares the simulator's memory: copy, as documented
        return self.particle_q.numpy().copy()

    def velocities(self) -> np.ndarray:
        """Particle velocities, ``(P, 3)`` float32 (a host copy)."""
        return self.particle_v.numpy().copy()

    def max_speed(self) -> np.ndarray:
        """Largest particle speed per environment in m/s, ``(B,)``: reduced on the device, so
        only ``B`` numbers cross to the host (a settling check reads it every few frames)."""
        self._env_speed.zero_()
        wp.launch(
            kernels.max_speed_per_env,
            dim=self.batch.num_particles,
            inputs=[self.particle_v, self._particle_env],
            outputs=[self._env_speed],
            device=self.device,
        )
        return self._env_speed.numpy().astype(np.float64)

    def kinetic_energy(self) -> np.ndarray:
        """Kinetic energy per environment in joules, ``(B,)``."""
        self._env_energy.zero_()
        wp.launch(
            kernels.accumulate_kinetic_energy,
            dim=self.batch.num_particles,
            inputs=[self.particle_v, self._inv_mass, self._particle_env],
            outputs=[self._env_energy],
            device=self.device,
        )
        return self._env_energy.numpy()

    # --------------------------------------------------------------- grippers
    @property
    def gripper_positions(self) -> np.ndarray:
        """Current gripper positions, ``(B, 2, 3)`` (a copy)."""
        return self._gripper_host.reshape(self.num_envs, GRIPPERS_PER_ENV, 3).copy()

    def held_counts(self) -> np.ndarray:
        """Number of particles each gripper holds, ``(B, 2)``."""
        held = self._grasp_gripper_host[self._grasp_gripper_host >= 0]
        return np.bincount(held, minlength=self.num_envs * GRIPPERS_PER_ENV).reshape(self.num_envs, -1)

    def held_indices(self, env: int, arm: int) -> np.ndarray:
        """Local indices (within the environment) of the particles gripper ``arm`` holds."""
        sl = self.batch.env_slice(env)
        return np.nonzero(self._grasp_gripper_host[sl] == env * GRIPPERS_PER_ENV + arm)[0]

    def grasp(
        self, points: np.ndarray, active: np.ndarray, radius: float, patch_ratio: float | None = None
    ) -> np.ndarray:
        """Close grippers on the particles within ``radius`` of 3D points.

        Args:
            points: Grasp points, ``(B, 2, 3)``; the gripper is placed there.
            active: Which grippers close, ``(B, 2)`` bool. Particles already held stay with
                their gripper.
            radius: Grasp radius in metres.
            patch_ratio: If given, only particles within ``patch_ratio * radius`` along the
                cloth (geodesic rest distance) of the particle nearest the grasp point are
                taken: a gripper closing on a pile pinches one patch of cloth, not every fold
                that happens to lie within its radius (which would tear the garment apart).

        Returns:
            Particles grasped per gripper, ``(B, 2)``; 0 where nothing lies within the radius.
        """
        points = np.asarray(points, dtype=np.float32).reshape(self.num_envs, GRIPPERS_PER_ENV, 3)
        active = np.asarray(active, dtype=bool).reshape(self.num_envs, GRIPPERS_PER_ENV)
        if not np.all(np.isfinite(points[active])):
            raise ValueError("grasp points must be finite")
        q = self.positions()
        offsets = self._grasp_offset.numpy()
        grippers = self._gripper_host.reshape(self.num_envs, GRIPPERS_PER_ENV, 3)
        counts = np.zeros((self.num_envs, GRIPPERS_PER_ENV), dtype=np.int64)
        for env, arm in zip(*np.nonzero(active)):
            sl = self.batch.env_slice(env)
            free = self._grasp_gripper_host[sl] == FREE
            distance = np.linalg.norm(q[sl] - points[env, arm], axis=1)
            near = free & (distance <= radius)
            if patch_ratio is not None and near.any():
                seed = int(np.argmin(np.where(near, distance, np.inf)))
                near &= self._geodesic_from(env, np.array([seed]), patch_ratio * radius) <= patch_ratio * radius
            chosen = np.nonzero(near)[0] + sl.start
            gripper = env * GRIPPERS_PER_ENV + arm
            self._grasp_gripper_host[chosen] = gripper
            offsets[chosen] = q[chosen] - points[env, arm]
            grippers[env, arm] = points[env, arm]
            counts[env, arm] = len(chosen)
            if len(chosen):
                self._attach_tethers(env, arm, chosen)
        self._grasp_gripper.assign(self._grasp_gripper_host)
        self._grasp_offset.assign(offsets)
        self._tether_anchor.assign(self._tether_anchor_host)
        self._tether_length.assign(self._tether_length_host)
        return counts

    def _edge_graph(self, env: int):
        """Sparse graph of the garment's edges weighted by rest length (cached per environment)."""
        if env not in self._edge_graphs:
            from scipy.sparse import csr_matrix

            sl = self.batch.env_slice(env)
            ns = self.topology.num_stretch
            pairs, rest = self.topology.pairs[:ns], self.topology.rest_length[:ns]
            mine = (pairs[:, 0] >= sl.start) & (pairs[:, 0] < sl.stop)
            p, r = pairs[mine] - sl.start, rest[mine]
            n = sl.stop - sl.start
            self._edge_graphs[env] = csr_matrix((r, (p[:, 0], p[:, 1])), shape=(n, n))
        return self._edge_graphs[env]

    def _geodesic_from(self, env: int, sources: np.ndarray, limit: float = np.inf) -> np.ndarray:
        """Rest distance along the mesh edges from the nearest of ``sources`` (local indices)."""
        from scipy.sparse.csgraph import dijkstra

        return dijkstra(self._edge_graph(env), directed=False, indices=sources, min_only=True, limit=limit)

    def _attach_tethers(self, env: int, arm: int, held: np.ndarray) -> None:
        from scipy.sparse.csgraph import dijkstra

        sl = self.batch.env_slice(env)
        dist, _, source = dijkstra(
            self._edge_graph(env), directed=False, indices=held - sl.start,
            return_predecessors=True, min_only=True,
        )
        reachable = np.isfinite(dist) & (source >= 0)
        anchor = np.where(reachable, source + sl.start, -1).astype(np.int32)
        anchor[held - sl.start] = -1
        self._tether_anchor_host[sl, arm] = anchor
        self._tether_length_host[sl, arm] = np.where(reachable, dist * self.config.tether_slack, 0.0)

    def release(self, which: np.ndarray | None = None) -> None:
        """Open grippers, ``which`` ``(B, 2)`` bool (default all). Released particles keep the
        velocity of their last substep."""
        if which is None:
            which = np.ones((self.num_envs, GRIPPERS_PER_ENV), dtype=bool)
        which = np.asarray(which, dtype=bool).reshape(self.num_envs, GRIPPERS_PER_ENV)
        ids = np.nonzero(which.reshape(-1))[0]
        self._grasp_gripper_host[np.isin(self._grasp_gripper_host, ids)] = FREE
        self._grasp_gripper.assign(self._grasp_gripper_host)
        for env, arm in zip(*np.nonzero(which)):
            self._tether_anchor_host[self.batch.env_slice(env), arm] = -1
        self._tether_anchor.assign(self._tether_anchor_host)

    def freeze(self, envs: np.ndarray) -> None:
        """Stop environments ``envs`` ``(B,)`` bool where they are: their particles keep their
        positions, have zero velocity and take no part in any constraint until :meth:`unfreeze`.
        Grippers of a frozen environment let go."""
        envs = np.asarray(envs, dtype=bool).reshape(self.num_envs)
        if not envs.any():
            return
        self.release(np.repeat(envs[:, None], GRIPPERS_PER_ENV, axis=1))
        self._grasp_gripper_host[envs[self.batch.vertex_env]] = FROZEN
        self._grasp_gripper.assign(self._grasp_gripper_host)
        velocities = self.particle_v.numpy().copy()
        velocities[envs[self.batch.vertex_env]] = 0.0
        self.particle_v.assign(velocities)

    def unfreeze(self) -> None:
        """Let every frozen environment move again (from rest)."""
        self._grasp_gripper_host[self._grasp_gripper_host == FROZEN] = FREE
        self._grasp_gripper.assign(self._grasp_gripper_host)

    @property
    def frozen(self) -> np.ndarray:
        """Which environments are frozen, ``(B,)`` bool."""
        first = self.batch.vertex_start[:-1]
        return self._grasp_gripper_host[first] == FROZEN

    # ------------------------------------------------------------- stepping
    def step(self, gripper_targets: np.ndarray | None = None) -> None:
        """Advance one frame; each gripper moves in a straight line to its target, ``(B, 2, 3)``
        (default: grippers hold still)."""
        start = self._gripper_host.copy()
        if gripper_targets is not None:
            targets = np.asarray(gripper_targets, dtype=np.float32).reshape(-1, 3)
            if targets.shape != start.shape or not np.all(np.isfinite(targets)):
                raise ValueError(
                    f"gripper_targets must be finite with shape ({self.num_envs}, 2, 3), got {np.shape(gripper_targets)}"
                )
            self._gripper_host[:] = targets
        self._gripper_start.assign(start)
        self._gripper_end.assign(self._gripper_host)
        self.moves += 1
        if self.device.is_cuda and self.config.use_cuda_graph:
            if self._graph is None:
                self._graph = self._capture_frame()
            if self._graph is not None:
                wp.capture_launch(self._graph)
                self.time += self.config.frame_dt
                return
        self._simulate_frame()
        self.time += self.config.frame_dt

    def simulate(self, seconds: float, check: bool = True) -> None:
        """Advance ``seconds`` with grippers holding still; then check the state."""
        for _ in range(max(1, round(seconds * self.config.fps))):
            self.step()
        if check:
            self.check()

    def _capture_frame(self):
        try:
            with wp.ScopedCapture(device=self.device) as capture:
                self._simulate_frame()
            return capture.graph
        except Exception as exc:  # a driver without graph support: run kernels directly
            log.warning("CUDA graph capture failed (%s); stepping without graphs", exc)
            self.config.use_cuda_graph = False
            return None

    def _simulate_frame(self) -> None:
        if self._frame_commands is None:
            self._frame_commands = self._record_frame()
        for command in self._frame_commands:
            command()

    def _record_frame(self) -> list:
        """The launches of one frame with their arguments bound once (``record_cmd``): replaying
        them skips Warp's per-launch argument packing, the CPU analogue of a CUDA graph."""
        cfg, dev, P = self.config, self.device, self.batch.num_particles
        dt = cfg.substep_dt
        decay = float(np.exp(-cfg.velocity_damping * dt))
        gravity = wp.vec3(0.0, 0.0, cfg.gravity)
        commands = []

        def launch(kernel, dim, inputs, outputs):
            command = wp.launch(kernel, dim=dim, inputs=inputs, outputs=outputs, device=dev, record_cmd=True)
            commands.append(command.launch)

        for s in range(cfg.substeps):
            if cfg.air_drag > 0.0:
                launch(
                    kernels.apply_air_drag, len(self.batch.faces),
                    [self.particle_q, self._inv_mass, self._grasp_gripper, self._faces, cfg.air_drag, dt],
                    [self.particle_v],
                )
            launch(
                kernels.predict_positions, P,
                [
                    self.particle_v, self._inv_mass, self._grasp_gripper, self._grasp_offset,
                    self._gripper_start, self._gripper_end, (s + 1) / cfg.substeps, gravity,
                    decay, cfg.max_speed, dt,
                ],
                [self.particle_q, self.particle_q_prev],
            )
            if s % cfg.contact_list_interval == 0:
                commands.append(self._build_hash_grid)
                launch(
                    kernels.build_contact_lists, P,
                    [
                        self._grid.id, self.particle_q, self._particle_env, self._search_radius,
                        self._ring_start, self._ring_neighbors,
                    ],
                    [self._contact_list, self._contact_count],
                )
            for _ in range(cfg.iterations):
                launch(
                    kernels.solve_distance_constraints, len(self.topology.pairs),
                    [
                        self.particle_q, self._inv_mass, self._grasp_gripper, self._pairs,
                        self._rest_length, self._compliance, dt,
                    ],
                    [self._delta, self._delta_count],
                )
                launch(
                    kernels.solve_self_collisions, P,
                    [
                        self.particle_q, self.particle_q_prev, self._inv_mass, self._grasp_gripper,
                        self._particle_env, self._contact_distance, self._contact_list,
                        self._contact_count, cfg.self_friction,
                    ],
                    [self._delta, self._delta_count],
                )
                launch(
                    kernels.project_particles, P,
                    [
                        self._delta, self._delta_count, cfg.relaxation, self.particle_q_prev,
                        self._inv_mass, self._grasp_gripper, cfg.table_thickness,
                        cfg.table_static_friction, cfg.table_kinetic_friction,
                        self._tether_anchor, self._tether_length,
                    ],
                    [self.particle_q],
                )
            launch(kernels.update_velocities, P, [self.particle_q, self.particle_q_prev, 1.0 / dt], [self.particle_v])
        return commands

    def _build_hash_grid(self) -> None:
        self._grid.build(self.particle_q, self._grid_cell, groups=self._particle_env)

    # ---------------------------------------------------------------- checks
    def broken_envs(self) -> np.ndarray:
        """Per-environment fault code, ``(B,)``: 0 fine, 1 NaN or far-flung, 2 over-stretched."""
        self._env_flags.zero_()
        wp.launch(
            kernels.flag_broken_particles,
            dim=self.batch.num_particles,
            inputs=[self.particle_q, self.particle_v, self._particle_env, self.config.position_bound],
            outputs=[self._env_flags],
            device=self.device,
        )
        wp.launch(
            kernels.flag_overstretched_constraints,
            dim=self.topology.num_stretch,
            inputs=[self.particle_q, self._pairs, self._rest_length, self._particle_env, self.config.max_strain],
            outputs=[self._env_flags],
            device=self.device,
        )
        return self._env_flags.numpy()

    def check(self) -> None:
        """Raise :class:`SimulationError` naming every garment whose state is invalid."""
        flags = self.broken_envs()
        if np.any(flags):
            reasons = {1: "non-finite or far-flung particles", 2: f"edges stretched beyond {self.config.max_strain}x rest length"}
            bad = [
                f"env {b} ({self.batch.garments[b].name}): {reasons[int(f)]}" for b, f in enumerate(flags) if f
            ]
            raise SimulationError(f"cloth simulation broke down at t = {self.time:.3f} s: " + "; ".join(bad))


def max_edge_strain(sim: ClothSim) -> np.ndarray:
    """Largest stretch-edge length over rest length per environment, ``(B,)`` (a diagnostic)."""
    q = sim.positions()
    pairs = sim.topology.pairs[: sim.topology.num_stretch]
    ratio = np.linalg.norm(q[pairs[:, 0]] - q[pairs[:, 1]], axis=1) / sim.topology.rest_length[: sim.topology.num_stretch]
    env = sim.batch.vertex_env[pairs[:, 0]]
    out = np.zeros(sim.num_envs)
    np.maximum.at(out, env, ratio)
    return out

