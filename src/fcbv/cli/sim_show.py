"""``fcbv sim show``: one garment flat, crumpled, and after one scripted action, side by side."""

from __future__ import annotations

from pathlib import Path

from jsonargparse import ArgumentParser, Namespace

from fcbv.cli.common import UsageError, check_device
from fcbv.cli.sim_inputs import add_garment_arguments, add_sim_arguments, garment_spec

#: ``fcbv sim show --action`` choices: a primitive at the scripted policy's pixels, or its own choice.
ACTIONS = ("fling", "pick_place", "drag", "done", "scripted")


def sim_show_arguments(parser: ArgumentParser) -> None:
    add_garment_arguments(parser, default=460)
    parser.add_argument("--out", type=str, default="sim_show.png", help="PNG file to write")
    parser.add_argument(
        "--action", type=str, default="fling",
        help=f"One of {', '.join(ACTIONS)}; pixels are the scripted policy's choice for that primitive",
    )
    add_sim_arguments(parser)


def scripted_action(primitive: str, obs, policy_config=None):
    """The action ``primitive`` (one of :data:`ACTIONS`) at the scripted policy's pixels for
    ``obs``; ``scripted``: the scripted policy's own choice."""
    from fcbv.vocabulary import Action
    from fcbv.sim.scripted import ScriptedPolicy, ScriptedPolicyConfig, fling_pixels, pick_place_pixels

    c = policy_config or ScriptedPolicyConfig()
    if primitive == "scripted":
        return ScriptedPolicy(c).act(obs)
    if primitive == "done":
        return Action("done")
    if primitive == "pick_place":
        return Action("pick_place", *pick_place_pixels(obs.mask, c.inset_px, c.place_distance_px, 0.0, c.sector_deg))
    return Action(primitive, *fling_pixels(obs.mask, c.inset_px, c.min_grasp_separation_px))


def run_sim_show(cfg: Namespace) -> int:
    """Render the garment flat, crumpled and after ``--action`` into one PNG strip, with the
    coverage of each; a loaded mesh also gets a line on what the loader did with its triangles."""
    from fcbv.io import check_writable
    from fcbv.sim import show
    from fcbv.sim.env import GarmentEnv

    if cfg.action not in ACTIONS:
        raise UsageError(f"--action {cfg.action!r} is not one of {', '.join(ACTIONS)}")
    out = Path(cfg.out)
    check_writable(out.parent if str(out.parent) else Path("."))
    check_device(cfg.device)
    spec = garment_spec(cfg, cfg.sim)
    env = GarmentEnv(cfg.sim, device=cfg.device)
    flat = env.reset(spec, seed=cfg.seed, crumpled=False)
    flat_cov = float(env.coverage[0])
    crumpled = env.reset(spec, seed=cfg.seed)
    crumpled_cov = float(env.coverage[0])
    action = scripted_action(cfg.action, crumpled)
    after, _, after_cov, _ = env.step(action)
    frames = [
        show.caption(flat.rgb, f"flat  cov {flat_cov:.2f}"),
        show.caption(crumpled.rgb, f"crumpled  cov {crumpled_cov:.2f}", action),
        show.caption(after.rgb, f"after {action.primitive.value}  cov {after_cov:.2f}"),
    ]
    path = show.save_image(show.strip(frames), out)
    garment = env.batch.garments[0]
    if "remeshed" in garment.params:  # a loaded mesh: say what the loader did with its triangles
        file_vertices = int(garment.params["file_vertices"])
        print(f"{garment.name}: re-triangulated at {cfg.sim.garments.edge_length:g} m edges, {file_vertices} file vertices -> "
              f"{garment.num_vertices}" if garment.params["remeshed"] else f"{garment.name}: kept the file's triangles ({file_vertices} vertices)")
    print(f"{garment.name} ({garment.size:.2f} m across): flat {flat_cov:.3f}, crumpled {crumpled_cov:.3f}, "
          f"after {action.primitive.value} {after_cov:.3f} -> {path}")
    return 0
