"""Public real-garment meshes through the loader: load, crumple, fling (the table in docs/garments.md).

    python benchmarks/real_meshes.py --meshes /tmp/meshes --out docs/results/meshes/real_meshes.json \
        --docs docs/garments.md
    python benchmarks/real_meshes.py --meshes /tmp/meshes --out docs/results/meshes/real_meshes.json \
        --docs docs/garments.md --docs_only   # the table again, from the JSON file

The meshes are third-party files, not part of fcbv: get them with ``git show`` from the
repositories in :data:`MESHES` (commit and path given) into the ``--meshes`` folder, under the
file names used here. For each mesh:

* **before**: the file's own triangles (``remesh="never"``), crumpled with seeds ``0 ..
  --before_seeds-1``; the crumples that stopped with a :class:`SimulationError` are counted;
* **after**: the default loader (``remesh="auto"``), crumpled with seeds ``0 .. --seeds-1``
  (breakdowns counted), the crumpled coverage of the first ``--coverage_seeds`` seeds, and the
  coverage after one fling from each of those crumpled states (the scripted policy's fling
  pixels, as ``fcbv sim show`` uses).

Every number comes from ``SimConfig()`` defaults on the CPU. Writes one JSON file and, with
``--docs``, replaces the table between the ``<!-- real-meshes table -->`` markers of that file.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np

#: file name -> where it comes from and how to load it (up_axis: hem-to-collar axis of the file).
MESHES: dict[str, dict] = {
    "berkeley_tshirt.obj": {
        "name": "T-shirt (Berkeley garment library, ARCSim)",
        "repo": "contactrika/dedo", "commit": "4af113d9342d7d6ec1c5eb5209af53626caa92c0",
        "path": "dedo/data/berkeley_garments/tshirt.obj", "license": "MIT (DEDO)", "up_axis": "y",
    },
    "dedo_tshirt_0.obj": {
        "name": "T-shirt (DEDO, Blender)",
        "repo": "contactrika/dedo", "commit": "4af113d9342d7d6ec1c5eb5209af53626caa92c0",
        "path": "dedo/data/cloth/tshirt_0.obj", "license": "MIT", "up_axis": "y",
    },
    "diffavatar_polo.obj": {
        "name": "polo shirt (DiffAvatar, CLO export, cm)",
        "repo": "facebookresearch/DiffAvatar", "commit": "acffeec044eb03ae64c84d0ca9beeafaa8970c31",
        "path": "meshes/polo.obj", "license": "MIT", "up_axis": "y",
    },
    "diffavatar_tshirt.obj": {
        "name": "T-shirt (DiffAvatar, Blender)",
        "repo": "facebookresearch/DiffAvatar", "commit": "acffeec044eb03ae64c84d0ca9beeafaa8970c31",
        "path": "meshes/tshirt.obj", "license": "MIT", "up_axis": "y",
    },
    "snug_tshirt.obj": {
        "name": "T-shirt (SNUG, SMPL-fitted)",
        "repo": "isantesteban/snug", "commit": "a99f7422bdbd2b5dea6f23a69f65f024b9202a1f",
        "path": "assets/meshes/tshirt.obj", "license": "non-commercial research", "up_axis": "y",
    },
    "snug_tank.obj": {
        "name": "tank top (SNUG, SMPL-fitted)",
        "repo": "isantesteban/snug", "commit": "a99f7422bdbd2b5dea6f23a69f65f024b9202a1f",
        "path": "assets/meshes/tank.obj", "license": "non-commercial research", "up_axis": "y",
    },
}

TABLE_MARK = "<!-- real-meshes table -->"


def crumples(env, garment, seeds: range) -> tuple[dict[int, float], dict[int, list], dict[int, str]]:
    """Crumple ``garment`` once per seed: coverage and particle positions of each crumpled state,
    and the message of each crumple that stopped with a :class:`SimulationError`, by seed."""
    from fcbv.sim.cloth import SimulationError

    coverage, positions, errors = {}, {}, {}
    for seed in seeds:
        try:
            env.reset(garment, seed=seed)
        except SimulationError as error:
            errors[seed] = str(error)
            env.sim = None  # rebuild the simulator after a breakdown
            continue
        coverage[seed] = float(env.coverage[0])
        positions[seed] = env.garment_positions()
    return coverage, positions, errors


def fling_after(env, garment, seed: int, positions: list) -> float:
    """Coverage after the scripted policy's fling from a crumpled state."""
    from fcbv.sim.scripted import ScriptedPolicyConfig, fling_pixels
    from fcbv.vocabulary import Action

    c = ScriptedPolicyConfig()
    obs = env.reset(garment, seed=seed, positions=positions)
    _, _, after, _ = env.step(Action("fling", *fling_pixels(obs.mask, c.inset_px, c.min_grasp_separation_px)))
    return float(after)


def measure(path: Path, meta: dict, args) -> dict:
    from fcbv.sim.env import GarmentEnv, SimConfig
    from fcbv.sim.garments import load_garment

    config = SimConfig()
    row = {"file": path.name, **meta}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        garment = load_garment(path, config.garments, up_axis=meta["up_axis"])
        before = load_garment(path, replace(config.garments, remesh="never"), up_axis=meta["up_axis"])
    row["loader_reports"] = sorted({str(w.message).split(": ", 1)[-1] for w in caught})
    row["file_vertices"] = int(garment.params["file_vertices"])
    row["vertices"] = garment.num_vertices
    row["remeshed"] = bool(garment.params["remeshed"])
    row["scale"] = garment.params["scale"]
    row["size_m"] = round(garment.size, 3)
    row["labels"] = sorted(garment.labels)
    start = time.perf_counter()
    env = GarmentEnv(config)
    _, _, errors = crumples(env, before, range(args.before_seeds))
    row["before"] = {"seeds": args.before_seeds, "breakdowns": len(errors), "first_error": next(iter(errors.values()), None)}
    env = GarmentEnv(config)
    env.reset(garment, seed=0, crumpled=False)
    row["flat_coverage"] = float(env.coverage[0])
    coverage, positions, errors = crumples(env, garment, range(args.seeds))
    row["after"] = {"seeds": args.seeds, "breakdowns": len(errors), "first_error": next(iter(errors.values()), None)}
    ok = sorted(coverage)[: args.coverage_seeds]
    flung = [fling_after(env, garment, s, positions[s]) for s in ok]
    row["coverage_seeds"] = ok
    row["crumpled_coverage"] = [round(coverage[s], 4) for s in ok]
    row["fling_coverage"] = [round(f, 4) for f in flung]
    row["crumpled_mean"] = round(float(np.mean([coverage[s] for s in ok])), 4)
    row["fling_mean"] = round(float(np.mean(flung)), 4)
    row["wall_s"] = round(time.perf_counter() - start, 1)
    return row


def table(rows: list[dict]) -> str:
    head = ("| mesh | origin (repo, path, license) | file vertices | loader | vertices | crumple breakdowns: file's triangles / re-triangulated "
            "| crumpled coverage (mean of 5) | after one fling (mean of 5) |")
    lines = [head, "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        did = (f"re-triangulated, {r['size_m']:.2f} m across" if r["remeshed"] else "kept its triangles") + f", scale {r['scale']:g}"
        lines.append(
            f"| {r['name']} | [{r['repo']}](https://github.com/{r['repo']}) `{r['path']}` ({r['license']}) | {r['file_vertices']} | {did} "
            f"| {r['vertices']} | {r['before']['breakdowns']} of {r['before']['seeds']} / {r['after']['breakdowns']} of {r['after']['seeds']} "
            f"| {r['crumpled_mean']:.3f} | {r['fling_mean']:.3f} |"
        )
    return "\n".join(lines)


def write_docs(path: Path, text: str) -> None:
    doc = path.read_text()
    first, rest = doc.split(TABLE_MARK, 1)
    _, last = rest.split(TABLE_MARK, 1)
    path.write_text(f"{first}{TABLE_MARK}\n{text}\n{TABLE_MARK}{last}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--meshes", type=Path, required=True, help="Folder holding the files of MESHES")
    parser.add_argument("--only", nargs="*", default=None, help="File names of MESHES to run (default: all)")
    parser.add_argument("--seeds", type=int, default=20, help="Seeded crumples per mesh (breakdowns counted)")
    parser.add_argument("--coverage_seeds", type=int, default=5, help="Seeds whose coverage and fling are reported")
    parser.add_argument("--before_seeds", type=int, default=5, help="Seeded crumples of the file's own triangles")
    parser.add_argument("--out", type=Path, required=True, help="JSON file to write")
    parser.add_argument("--docs", type=Path, default=None, help="Markdown file whose table to replace")
    parser.add_argument("--docs_only", action="store_true", help="Write --docs from the existing --out file; run nothing")
    args = parser.parse_args()
    if args.docs_only:
        write_docs(args.docs, json.loads(args.out.read_text())["table"])
        return
    rows = []
    for name in args.only or MESHES:
        row = measure(args.meshes / name, MESHES[name], args)
        print(json.dumps(row), flush=True)
        rows.append(row)
    result = {"platform": platform.platform(), "processor": platform.processor(), "rows": rows, "table": table(rows)}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    if args.docs is not None:
        write_docs(args.docs, result["table"])


if __name__ == "__main__":
    main()
