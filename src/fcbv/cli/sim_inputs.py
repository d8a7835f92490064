"""The simulator's inputs on the command line (``fcbv demo``, ``fcbv sim show``): the
:class:`~fcbv.sim.env.SimConfig` group and the device, and the garment to crumple (a registry
id or a mesh file), validated before any simulation."""

from __future__ import annotations

from jsonargparse import ArgumentParser, Namespace

from fcbv.cli.common import UsageError, warnings_as_lines


def add_sim_arguments(parser: ArgumentParser) -> None:
    """``--sim.*`` (a SimConfig; ``--config FILE`` loads it) and ``--device``."""
    from fcbv.sim.env import SimConfig

    parser.add_class_arguments(SimConfig, "sim", help="Simulator settings (--config FILE loads them from YAML)")
    parser.add_argument("--device", type=str, default="cpu", help="Warp device: cpu or cuda:0")


def add_garment_arguments(parser: ArgumentParser, default: int) -> None:
    """``--garment`` (registry id ``default`` unless given) or ``--mesh`` with its units, and the
    crumpling ``--seed``."""
    parser.add_argument("--garment", type=int, default=default, help="Registry id 0-498 (450-498 are unseen)")
    parser.add_argument("--mesh", type=str | None, default=None, help="A garment mesh file (.obj/.ply) instead of --garment")
    parser.add_argument("--up_axis", type=str | None, default=None, help="The mesh's hem-to-collar axis (y for CLOTH3D)")
    parser.add_argument("--scale", type=float | None, default=None,
                        help="Metres per unit of the --mesh file (0.01 for centimetres); default: its header's units, else detected from its size")
    parser.add_argument("--seed", type=int, default=0, help="Crumpling seed")


def garment_spec(cfg: Namespace, sim_config):
    """A registry id or a loaded mesh, validated before any simulation; the units the loader
    chose for a mesh are one ``fcbv: warning:`` line on stderr."""
    from fcbv.sim.garments import GarmentScaleWarning, load_garment, split_of_id

    if cfg.seed < 0:  # numpy seeds are non-negative
        raise UsageError(f"--seed must be >= 0, got {cfg.seed}")
    if cfg.mesh is not None:
        with warnings_as_lines(GarmentScaleWarning):
            return load_garment(cfg.mesh, sim_config.garments, scale=cfg.scale, up_axis=cfg.up_axis)
    if cfg.scale is not None:
        raise UsageError("--scale is the metres per unit of a --mesh file; it needs --mesh")
    split_of_id(cfg.garment, sim_config.garments)  # raises GarmentError naming the valid range
    return cfg.garment


def describe_garment(env, spec) -> str:
    """``name (split, style, N vertices)`` of a registry id or a loaded garment."""
    g = env.registry[spec] if isinstance(spec, int) else spec
    return f"{g.name} ({g.split}, {g.style}, {g.num_vertices} vertices)"
