"""Garments: the mesh type every part of fcbv consumes, a procedural "tops" generator and a loader.

Conventions (shared by the simulator, camera, coverage and oracle):

* metres, z up; a garment's flat rest state lies in the xy plane with its back layer at z = 0 and
  its front layer at z = ``layer_gap``, seam vertices (shared by both layers) half-way;
* the garment's collar points towards +y and its hem towards -y; "left" means the -x side as seen
  from above with the front layer up;
* faces are oriented so that normals point out of the garment: +z on the front layer, -z on the
  back layer. A ray that hits a face from its front side sees the outside of the garment.
"""

from __future__ import annotations

import math
import numbers
import re
import warnings
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
import shapely
import shapely.geometry
import shapely.validation
import trimesh
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from fcbv.config import check_ranges

#: Names of the semantic landmarks a generated garment carries in ``Garment.labels``.
LANDMARKS: tuple[str, ...] = (
    "left_shoulder",
    "right_shoulder",
    "left_cuff",
    "right_cuff",
    "left_hem",
    "right_hem",
    "collar",
)


def _unique_edges(faces: np.ndarray, num_vertices: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unique undirected edges of ``faces`` (F, 3).

    Returns:
        ``(edges (E, 2) int64 with sorted rows, inverse (3F,) edge of each face side, counts (E,))``;
        face side ``k * F + f`` is edge ``(faces[f, k], faces[f, (k + 1) % 3])``.
    """
    faces = np.asarray(faces, dtype=np.int64)
    sides = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    n = max(int(num_vertices), 1)
    keys, inverse, counts = np.unique(sides[:, 0] * n + sides[:, 1], return_inverse=True, return_counts=True)
    return np.stack([keys // n, keys % n], axis=1), inverse.reshape(-1), counts


def _first_unique_faces(faces: np.ndarray, num_vertices: int) -> np.ndarray:
    """Sorted indices of the first copy of every face (same three vertices, any order)."""
    ordered = np.sort(np.asarray(faces, dtype=np.int64), axis=1)
    n = max(int(num_vertices), 1)
    if n < 2**21:  # n**3 fits in int64: one 1-D key per face (much faster than unique(axis=0))
        _, first = np.unique((ordered[:, 0] * n + ordered[:, 1]) * n + ordered[:, 2], return_index=True)
    else:
        _, first = np.unique(ordered, axis=0, return_index=True)
    return np.sort(first)


class GarmentError(ValueError):
    """A garment mesh or garment parameter is invalid; the message names the fault."""


@dataclass(frozen=True, eq=False)
class Garment:
    """A two-layer garment mesh in its flat rest state, with canonical coordinates and labels.

    Attributes:
        name: Human-readable identifier (``"tshirt-0042"`` or a file name).
        vertices: Flat rest positions, shape ``(V, 3)``, float32, metres.
        faces: Triangles, shape ``(F, 3)``, int32, outward oriented.
        canonical: Per-vertex canonical coordinates, shape ``(V, 3)``, float32:
            ``(u, v, side)`` with ``u, v`` in [0, 1] the normalised position in the flat
            pattern (u left to right, v hem to collar) and ``side`` +1 front, -1 back,
            0 on a seam. Two garments are matched point to point through these.
        labels: Landmark name -> vertex indices (int64 arrays), see :data:`LANDMARKS`.
            A loaded mesh may lack some; consumers that need one say so.
        garment_id: Registry id (0-498) or ``None`` for a loaded mesh.
        split: ``"train"``, ``"unseen"`` or ``"external"`` (loaded from a file).
        style: Style name (``"tshirt"``, ``"long_sleeve"``, ...) or ``"mesh"``.
        params: The shape parameters the garment was generated from.
    """

    name: str
    vertices: np.ndarray
    faces: np.ndarray
    canonical: np.ndarray
    labels: dict[str, np.ndarray] = field(default_factory=dict)
    garment_id: int | None = None
    split: str = "external"
    style: str = "mesh"
    params: dict[str, float] = field(default_factory=dict)

    @property
    def num_vertices(self) -> int:
        return int(self.vertices.shape[0])

    @property
    def num_faces(self) -> int:
        return int(self.faces.shape[0])

    def edges(self) -> np.ndarray:
        """Unique undirected edges, shape ``(E, 2)``, int32, each row sorted."""
        return _unique_edges(self.faces, self.num_vertices)[0].astype(np.int32)

    def require_labels(self, *names: str) -> None:
        """Raise a clear error when a consumer needs landmarks this garment does not carry."""
        missing = [n for n in names if n not in self.labels or len(self.labels[n]) == 0]
        if missing:
            raise GarmentError(
                f"garment {self.name!r} has no landmark(s) {', '.join(missing)}; they are needed here "
                "(generated garments carry them; for a loaded mesh pass them with labels=...)"
            )

    @property
    def size(self) -> float:
        """The longer side of the flat garment's bounding box in the table plane (metres)."""
        extent = self.vertices[:, :2].max(axis=0) - self.vertices[:, :2].min(axis=0)
        return float(extent.max())

    @property
    def side(self) -> np.ndarray:
        """Per-vertex side, shape ``(V,)``, int8: +1 front layer, -1 back layer, 0 seam."""
        return np.rint(self.canonical[:, 2]).astype(np.int8)

    @property
    def layer_gap(self) -> float:
        """Height of the front layer above the back layer in the flat state (metres).

        Read it here rather than recomputing ``layer_gap_ratio * mean edge``: the mean edge of
        the two-layer mesh differs slightly from the pattern's, from which the gap was made.
        """
        return float(self.vertices[:, 2].max() - self.vertices[:, 2].min())

    def to_trimesh(self) -> trimesh.Trimesh:
        """The flat rest state as a :class:`trimesh.Trimesh` (no processing, same vertex order)."""
        return trimesh.Trimesh(self.vertices.astype(np.float64), self.faces, process=False)


# --------------------------------------------------------------------------------------------
# Configuration
# --------------------------------------------------------------------------------------------

#: Styles drawn for both splits.
SHARED_STYLES: tuple[str, ...] = ("tshirt", "long_sleeve", "tank_top", "crop_top", "tunic")
#: Styles that appear only in the unseen split (a shape family training never shows).
UNSEEN_ONLY_STYLES: tuple[str, ...] = ("batwing",)
#: Every style :func:`generate_garment` understands.
STYLES: tuple[str, ...] = SHARED_STYLES + UNSEEN_ONLY_STYLES

#: ``GarmentConfig.remesh`` values: when the loader re-triangulates a file's flattened outline.
REMESH_MODES: tuple[str, ...] = ("auto", "always", "never")

_SLEEVED_STYLES = ("tshirt", "long_sleeve", "crop_top", "tunic", "batwing")
_SPLITS = ("train", "unseen")

# Small geometric tolerances (not tunable quantities, so they live here and not in the config).
_NECK_ARC_SAMPLES = 48  # polyline resolution of a curved outline piece before resampling
_MIN_OPEN_SEGMENTS = 2  # an opening needs >= 1 unshared vertex, else its edge would be sewn shut
_CLEARANCE_INDEX_SKIP = 3  # boundary neighbours closer than this along the loop are not "far apart"
_DEGENERATE_AREA_REL = 1e-8  # face area below this * (mean edge)^2 counts as degenerate
_POSITION_ATOL = 1e-9  # metres; numerical noise when comparing generated coordinates
_GAP_ITERATIONS = 200  # fixed-point steps for the layer gap (converges in a handful)
_GAP_RTOL = 1e-10  # relative change at which the layer-gap iteration stops


@dataclass(frozen=True)
class ParamRanges:
    """Uniform ``(low, high)`` ranges of the shape parameters of one split.

    Lengths are metres at real garment scale (our choice: adult tops, CLOTH3D-like sizes; the
    paper gives no numbers). Widths are flat-pattern widths (half a circumference).
    """

    body_width: tuple[float, float] = (0.44, 0.56)  # chest width at the underarm
    body_length: tuple[float, float] = (0.62, 0.74)  # hem to neck-side point, regular tops
    crop_length_ratio: tuple[float, float] = (0.70, 0.80)  # crop top length / body_length
    tunic_length_ratio: tuple[float, float] = (1.18, 1.32)  # tunic length / body_length
    hem_flare: tuple[float, float] = (0.0, 0.08)  # hem half-width / chest half-width - 1
    shoulder_width_ratio: tuple[float, float] = (0.88, 1.0)  # shoulder-tip span / body_width
    shoulder_drop: tuple[float, float] = (0.02, 0.045)  # shoulder tip below neck-side point
    neck_width: tuple[float, float] = (0.15, 0.20)  # neck opening width
    neck_depth: tuple[float, float] = (0.05, 0.10)  # neck opening depth below neck-side point
    armhole_depth: tuple[float, float] = (0.19, 0.24)  # shoulder tip to underarm, vertically
    short_sleeve_length: tuple[float, float] = (0.17, 0.24)  # along the sleeve's top seam
    long_sleeve_length: tuple[float, float] = (0.50, 0.60)  # along the sleeve's top seam
    sleeve_width: tuple[float, float] = (0.13, 0.17)  # cuff opening of a short sleeve
    long_cuff_width: tuple[float, float] = (0.09, 0.12)  # cuff opening of a long sleeve
    sleeve_angle_deg: tuple[float, float] = (15.0, 35.0)  # sleeve axis below horizontal
    strap_width: tuple[float, float] = (0.05, 0.08)  # tank-top strap width at the shoulder

    def __post_init__(self) -> None:
        # positive lengths and ratios; a straight hem and a horizontal sleeve are 0
        rules = {f.name: "range>0" for f in fields(self)}
        check_ranges(self, **{**rules, "hem_flare": "range>=0", "sleeve_angle_deg": "range>=0"})


def _default_unseen_ranges() -> ParamRanges:
    # Each range overlaps the training range and reaches beyond it on one or both ends, so unseen
    # garments are a mix of familiar and novel proportions (our choice; CLOTH3D's split is by
    # garment instance, and its unseen tops differ in cut, which the batwing style stands for).
    return ParamRanges(
        body_width=(0.40, 0.60),
        body_length=(0.58, 0.78),
        crop_length_ratio=(0.66, 0.84),
        tunic_length_ratio=(1.12, 1.30),
        hem_flare=(0.0, 0.14),
        shoulder_width_ratio=(0.82, 1.04),
        shoulder_drop=(0.01, 0.055),
        neck_width=(0.13, 0.23),
        neck_depth=(0.04, 0.13),
        armhole_depth=(0.18, 0.26),
        short_sleeve_length=(0.15, 0.27),
        long_sleeve_length=(0.46, 0.64),
        sleeve_width=(0.12, 0.18),
        long_cuff_width=(0.08, 0.13),
        sleeve_angle_deg=(10.0, 42.0),
        strap_width=(0.045, 0.095),
    )


@dataclass(frozen=True)
class GarmentConfig:
    """Every number of the garment generator, registry and loader."""

    # --- mesh resolution -------------------------------------------------------------------
    edge_length: float = 0.02  # target mean edge (m); our choice: 1.5k-4k vertices per top
    layer_gap_ratio: float = 0.8  # front-layer height / mean edge; the simulator's
    #   self-collision distance uses the same ratio, so the flat state is at rest
    min_angle: float = 30.0  # Triangle's minimum angle (degrees, its "q" switch); our choice
    max_area_factor: float = 0.62  # Triangle's max area / edge_length^2; tuned so the mean
    #   edge is edge_length (an equilateral triangle has area 0.433 h^2)
    min_clearance_ratio: float = 1.0  # outline parts must stay this many edges apart
    landmark_radius_ratio: float = 1.6  # landmark = vertices within this many edges of a point

    # --- registry ------------------------------------------------------------------------
    base_seed: int = 20240607  # our choice; rng per garment is default_rng([base_seed, id])
    num_train: int = 450  # paper: CLOTH3D tops, 450 train instances
    num_unseen: int = 49  # paper: 49 unseen instances (499 in all)
    unseen_only_style_prob: float = 0.35  # share of unseen garments of an unseen-only style
    max_sample_tries: int = 50  # redraws until a parameter set gives a clean outline

    # --- shape parameter ranges ----------------------------------------------------------
    train: ParamRanges = field(default_factory=ParamRanges)
    unseen: ParamRanges = field(default_factory=_default_unseen_ranges)
    # the unseen-only batwing (dolman) cut: a sleeve merged into the body, deep underarm
    batwing_armhole_ratio: tuple[float, float] = (0.42, 0.55)  # underarm depth / length
    batwing_sleeve_length: tuple[float, float] = (0.30, 0.42)  # along the top seam (m)
    batwing_sleeve_angle_deg: tuple[float, float] = (8.0, 22.0)  # below horizontal

    # --- loader --------------------------------------------------------------------------
    merge_tolerance: float = 1e-6  # merge vertices closer than this * bbox diagonal (UV seams)
    metre_max_extent: float = 5.0  # a garment larger than this (m) must be in cm or mm
    metre_extent_range: tuple[float, float] = (0.3, 1.5)  # largest extent of a real top (m)
    unit_candidates: tuple[float, ...] = (0.01, 0.001)  # cm, then mm, as metre factors
    plausible_size_range: tuple[float, float] = (0.2, 2.0)  # size across a loaded top (m), else
    #   an error asking for its scale; our choice: a child's tank top to a T-pose long sleeve, with margin
    seam_band_ratio: float = 0.1  # |depth| below this * half the depth extent -> seam vertex
    max_faces: int = 20_000  # a file with more triangles is refused before any work; our choice:
    #   3x the densest procedural top at the default edge length (3k-6.5k faces), since simulation
    #   time grows with the particles and a 200k-face scan would run for minutes per action
    remesh: str = "auto"  # "always": re-triangulate the flat outline at edge_length; "never": keep
    #   the file's triangles; "auto" (our choice): keep them only where the edges already suit the simulator
    remesh_keep_edge_range: tuple[float, float] = (0.5, 1.6)  # "auto" keeps a mesh whose flat edges lie
    #   in this many edge_length ... (the generator's own spread, 99.8 % of its edges)
    remesh_keep_fraction: float = 0.99  # ... for at least this share of its edges
    max_side_overlap: float = 1.5  # a flattened side whose faces cover its outline this many times over
    #   folds onto itself and is refused; our choice: 13 public tops measure 1.00-1.11 (docs/garments.md)
    outline_simplify_ratio: float = 0.25  # outline detail below this * edge_length is smoothed away
    outline_corner_deg: float = 45.0  # outline turns sharper than this stay corners of the new mesh
    min_opening_ratio: float = 1.0  # outline runs (openings, seams) and corners closer than this *
    #   edge_length join their neighbours; our choice: keeping them would need edges shorter than the target

    def __post_init__(self) -> None:
        check_ranges(
            self,
            edge_length=">0",
            layer_gap_ratio=">0",
            min_angle=">=0 and <60",  # no triangle has all angles above 60 degrees
            max_area_factor=">0",
            min_clearance_ratio=">=0",
            landmark_radius_ratio=">0",
            base_seed=">=0",
            num_train=">=0",
            num_unseen=">=0",
            unseen_only_style_prob="0..1",
            max_sample_tries=">=1",
            batwing_armhole_ratio="range>0",
            batwing_sleeve_length="range>0",
            batwing_sleeve_angle_deg="range>=0",
            merge_tolerance=">=0",
            metre_max_extent=">0",
            metre_extent_range="range>0",
            unit_candidates=">0",
            plausible_size_range="range>0",
            seam_band_ratio="0..1",
            max_faces=">=1",
            remesh_keep_edge_range="range>0",
            remesh_keep_fraction="0..1",
            max_side_overlap=">=1",
            outline_simplify_ratio=">=0",
            outline_corner_deg=">0 and <180",
            min_opening_ratio=">=0",
        )
        if self.remesh not in REMESH_MODES:
            raise ValueError(f"GarmentConfig.remesh must be one of {', '.join(REMESH_MODES)}, got {self.remesh!r}")

    @property
    def num_garments(self) -> int:
        return self.num_train + self.num_unseen

    def ranges(self, split: str) -> ParamRanges:
        """The :class:`ParamRanges` of ``split`` (``"train"`` or ``"unseen"``)."""
        if split not in _SPLITS:
            raise GarmentError(f"unknown split {split!r}; expected one of {_SPLITS}")
        return self.train if split == "train" else self.unseen


# --------------------------------------------------------------------------------------------
# Parameters
# --------------------------------------------------------------------------------------------


def split_of_id(garment_id: int, config: GarmentConfig | None = None) -> str:
    """``"train"`` for ids ``0 .. num_train-1``, ``"unseen"`` for the next ``num_unseen`` ids."""
    config = config or GarmentConfig()
    if not (isinstance(garment_id, (int, np.integer)) and 0 <= garment_id < config.num_garments):
        raise GarmentError(
            f"garment id {garment_id!r} is out of range; valid ids are 0..{config.num_garments - 1} "
            f"(0..{config.num_train - 1} train, {config.num_train}..{config.num_garments - 1} unseen)"
        )
    return "train" if garment_id < config.num_train else "unseen"


def _uniform(rng: np.random.Generator, bounds: tuple[float, float]) -> float:
    low, high = bounds
    return float(rng.uniform(low, high))


def _draw_style(rng: np.random.Generator, split: str, config: GarmentConfig) -> str:
    if split == "unseen" and rng.uniform() < config.unseen_only_style_prob:
        return str(rng.choice(UNSEEN_ONLY_STYLES))
    return str(rng.choice(SHARED_STYLES))


def _draw_params(rng: np.random.Generator, style: str, split: str, config: GarmentConfig) -> dict:
    """One parameter set for ``style``; every value is a geometric quantity of the outline."""
    r = config.ranges(split)
    body_width = _uniform(rng, r.body_width)
    length = _uniform(rng, r.body_length)
    if style == "crop_top":
        length *= _uniform(rng, r.crop_length_ratio)
    elif style == "tunic":
        length *= _uniform(rng, r.tunic_length_ratio)
    params = {
        "body_width": body_width,
        "length": length,
        "hem_flare": _uniform(rng, r.hem_flare),
        "shoulder_drop": _uniform(rng, r.shoulder_drop),
        "neck_width": _uniform(rng, r.neck_width),
        "neck_depth": _uniform(rng, r.neck_depth),
    }
    if style == "tank_top":
        params["armhole_depth"] = _uniform(rng, r.armhole_depth)
        params["strap_width"] = _uniform(rng, r.strap_width)
        return params
    params["shoulder_width"] = body_width * _uniform(rng, r.shoulder_width_ratio)
    if style == "batwing":
        params["armhole_depth"] = length * _uniform(rng, config.batwing_armhole_ratio)
        params["sleeve_length"] = _uniform(rng, config.batwing_sleeve_length)
        params["sleeve_width"] = _uniform(rng, r.sleeve_width)
        params["sleeve_angle_deg"] = _uniform(rng, config.batwing_sleeve_angle_deg)
        return params
    params["armhole_depth"] = _uniform(rng, r.armhole_depth)
    if style == "long_sleeve":
        params["sleeve_length"] = _uniform(rng, r.long_sleeve_length)
        params["sleeve_width"] = _uniform(rng, r.long_cuff_width)
    else:
        params["sleeve_length"] = _uniform(rng, r.short_sleeve_length)
        params["sleeve_width"] = _uniform(rng, r.sleeve_width)
    params["sleeve_angle_deg"] = _uniform(rng, r.sleeve_angle_deg)
    return params


def sample_params(garment_id: int, config: GarmentConfig | None = None) -> tuple[str, dict[str, float]]:
    """Style and shape parameters of registry garment ``garment_id``, deterministic per id.

    The generator is ``np.random.default_rng([config.base_seed, garment_id])``; ids below
    ``num_train`` draw from ``config.train``, the others from ``config.unseen`` (and may be of an
    unseen-only style). A draw whose outline is not clean (self-intersecting, or parts closer
    than ``min_clearance_ratio`` edges) is redrawn from the same generator.

    Returns:
        ``(style, params)``; ``params`` maps names to floats (metres, angles in degrees).
    """
    config = config or GarmentConfig()
    split = split_of_id(garment_id, config)
    rng = np.random.default_rng([config.base_seed, int(garment_id)])
    style = _draw_style(rng, split, config)
    fault = ""
    for _ in range(config.max_sample_tries):
        params = _draw_params(rng, style, split, config)
        fault = _outline_fault(_resample_outline(_outline_pieces(style, params), config.edge_length), config)
        if not fault:
            return style, params
    raise GarmentError(
        f"garment {garment_id}: no clean {style} outline in {config.max_sample_tries} draws "
        f"(last fault: {fault}); widen the parameter ranges"
    )


# --------------------------------------------------------------------------------------------
# Outline: a symmetric polygon made of sewn and open pieces
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Piece:
    """A polyline of the outline, from its first to its last point (counter-clockwise)."""

    points: np.ndarray  # (k, 2)
    sewn: bool  # sewn pieces join the two layers; open pieces are openings of the garment
    tag: str  # "hem", "side", "underarm", "cuff", "sleeve_top", "shoulder", "neck", "armhole"


def _segment(a: Sequence[float], b: Sequence[float]) -> np.ndarray:
    return np.array([a, b], dtype=np.float64)


def _require(params: Mapping[str, float], names: Sequence[str], style: str) -> None:
    missing = [n for n in names if n not in params]
    if missing:
        raise GarmentError(f"style {style!r} needs parameter(s) {', '.join(missing)}")
    bad = [n for n in names if not (math.isfinite(params[n]) and params[n] >= 0)]
    if bad:
        raise GarmentError(f"style {style!r}: parameter(s) {', '.join(bad)} must be finite and >= 0")


def _neck_arc(neck_width: float, neck_depth: float, top: float) -> np.ndarray:
    """Quarter ellipse from the right neck-side point down to the neck centre."""
    t = np.linspace(math.pi / 2, 0.0, _NECK_ARC_SAMPLES)
    return np.stack([0.5 * neck_width * np.sin(t), top - neck_depth * np.cos(t)], axis=1)


def _right_half_sleeved(p: Mapping[str, float]) -> list[_Piece]:
    length, half_width = p["length"], 0.5 * p["body_width"]
    hem_half = half_width * (1.0 + p["hem_flare"])
    neck_side = np.array([0.5 * p["neck_width"], length])
    shoulder_tip = np.array([0.5 * p["shoulder_width"], length - p["shoulder_drop"]])
    underarm = np.array([half_width, shoulder_tip[1] - p["armhole_depth"]])
    angle = math.radians(p["sleeve_angle_deg"])
    along = np.array([math.cos(angle), -math.sin(angle)])  # sleeve axis, outwards and down
    across = np.array([-math.sin(angle), -math.cos(angle)])  # top seam -> underarm seam
    cuff_top = shoulder_tip + p["sleeve_length"] * along
    cuff_bottom = cuff_top + p["sleeve_width"] * across
    return [
        _Piece(_segment((0.0, 0.0), (hem_half, 0.0)), False, "hem"),
        _Piece(_segment((hem_half, 0.0), underarm), True, "side"),
        _Piece(_segment(underarm, cuff_bottom), True, "underarm"),
        _Piece(_segment(cuff_bottom, cuff_top), False, "cuff"),
        _Piece(_segment(cuff_top, shoulder_tip), True, "sleeve_top"),
        _Piece(_segment(shoulder_tip, neck_side), True, "shoulder"),
        _Piece(_neck_arc(p["neck_width"], p["neck_depth"], length), False, "neck"),
    ]


def _right_half_tank(p: Mapping[str, float]) -> list[_Piece]:
    length, half_width = p["length"], 0.5 * p["body_width"]
    hem_half = half_width * (1.0 + p["hem_flare"])
    neck_side = np.array([0.5 * p["neck_width"], length])
    strap_outer = np.array([neck_side[0] + p["strap_width"], length - p["shoulder_drop"]])
    underarm = np.array([half_width, strap_outer[1] - p["armhole_depth"]])
    # armhole: quarter ellipse scooped out of the body, from the underarm up to the strap
    t = np.linspace(0.0, math.pi / 2, _NECK_ARC_SAMPLES)
    armhole = np.stack(
        [
            half_width - (half_width - strap_outer[0]) * np.sin(t),
            strap_outer[1] - p["armhole_depth"] * np.cos(t),
        ],
        axis=1,
    )
    return [
        _Piece(_segment((0.0, 0.0), (hem_half, 0.0)), False, "hem"),
        _Piece(_segment((hem_half, 0.0), underarm), True, "side"),
        _Piece(armhole, False, "armhole"),
        _Piece(_segment(strap_outer, neck_side), True, "shoulder"),
        _Piece(_neck_arc(p["neck_width"], p["neck_depth"], length), False, "neck"),
    ]


_COMMON_PARAMS = ("body_width", "length", "hem_flare", "shoulder_drop", "neck_width", "neck_depth")
_SLEEVE_PARAMS = ("shoulder_width", "armhole_depth", "sleeve_length", "sleeve_width", "sleeve_angle_deg")
_TANK_PARAMS = ("armhole_depth", "strap_width")


def _outline_pieces(style: str, params: Mapping[str, float]) -> list[_Piece]:
    """The closed counter-clockwise outline, right half then the mirrored left half.

    The loop starts at the hem centre ``(0, 0)``; tags are prefixed ``right_`` / ``left_``.
    """
    if style not in STYLES:
        raise GarmentError(f"unknown garment style {style!r}; expected one of {STYLES}")
    if style == "tank_top":
        _require(params, _COMMON_PARAMS + _TANK_PARAMS, style)
        right = _right_half_tank(params)
    else:
        _require(params, _COMMON_PARAMS + _SLEEVE_PARAMS, style)
        right = _right_half_sleeved(params)
    mirror = np.array([-1.0, 1.0])
    left = [_Piece(pc.points[::-1] * mirror, pc.sewn, "left_" + pc.tag) for pc in reversed(right)]
    right = [_Piece(pc.points, pc.sewn, "right_" + pc.tag) for pc in right]
    return right + left


@dataclass(frozen=True)
class _Boundary:
    """The outline resampled at the edge length."""

    points: np.ndarray  # (Nb, 2), counter-clockwise, no repeated closing point
    sewn: np.ndarray  # (Nb,) bool, True where the vertex lies on a sewn piece (corners included)
    members: dict[str, np.ndarray]  # piece tag -> boundary indices on it (both end points)
    corners: dict[str, np.ndarray]  # named outline points used for landmarks, (2,) each


def _resample_polyline(points: np.ndarray, edge_length: float, min_segments: int) -> np.ndarray:
    """Equally spaced points along ``points`` at about ``edge_length``, last point excluded."""
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    n = max(min_segments, int(round(arc[-1] / edge_length)))
    s = arc[-1] * np.arange(n) / n
    return np.stack([np.interp(s, arc, points[:, 0]), np.interp(s, arc, points[:, 1])], axis=1)


def _resample_pieces(pieces: list[_Piece], edge_length: float) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """One closed loop of pieces resampled at ``edge_length``, each piece's end points kept.

    A vertex where a sewn piece meets an open one is sewn; an open piece gets at least
    ``_MIN_OPEN_SEGMENTS`` segments, so that it has an unshared vertex.

    Returns:
        ``(points (Nb, 2), sewn (Nb,) bool, members)``: the loop without its closing point, and
        piece tag -> indices of its points (both end points).
    """
    chunks, sewn, members = [], [], {}
    start = 0
    for k, pc in enumerate(pieces):
        pts = _resample_polyline(pc.points, edge_length, 1 if pc.sewn else _MIN_OPEN_SEGMENTS)
        previous_sewn = pieces[k - 1].sewn  # the first point also ends the previous piece
        flags = np.full(len(pts), pc.sewn)
        flags[0] = pc.sewn or previous_sewn
        chunks.append(pts)
        sewn.append(flags)
        members[pc.tag] = np.arange(start, start + len(pts) + 1)  # + the next piece's start
        start += len(pts)
    total = start
    members = {tag: idx % total for tag, idx in members.items()}
    return np.concatenate(chunks), np.concatenate(sewn), members


def _resample_outline(pieces: list[_Piece], edge_length: float) -> _Boundary:
    points, sewn, members = _resample_pieces(pieces, edge_length)
    corners = {}
    for side in ("left", "right"):
        hem = points[members[f"{side}_hem"]]
        corners[f"{side}_hem"] = hem[np.argmax(np.abs(hem[:, 0]))]
        # shoulder tip: where the shoulder seam meets the sleeve (or the armhole on a tank top)
        shoulder = pieces[[pc.tag for pc in pieces].index(f"{side}_shoulder")].points
        corners[f"{side}_shoulder"] = shoulder[0] if side == "right" else shoulder[-1]
    return _Boundary(points, sewn, members, corners)


def _outline_fault(boundary: _Boundary, config: GarmentConfig) -> str:
    """Why the resampled outline cannot be meshed cleanly, or ``""`` when it can."""
    polygon = shapely.geometry.Polygon(boundary.points)
    if not polygon.is_valid:
        return "the outline intersects itself"
    pts = boundary.points
    n = len(pts)
    dist = np.linalg.norm(pts[:, None, :] - pts[None, :, :], axis=2)
    idx = np.arange(n)
    gap = np.abs(idx[:, None] - idx[None, :])
    far_along_loop = np.minimum(gap, n - gap) >= _CLEARANCE_INDEX_SKIP
    closest = dist[far_along_loop].min()
    if closest < config.min_clearance_ratio * config.edge_length:
        return f"two parts of the outline are only {closest:.4f} m apart"
    return ""


# --------------------------------------------------------------------------------------------
# Triangulation and the two layers
# --------------------------------------------------------------------------------------------


def _triangulate(boundary: _Boundary, config: GarmentConfig) -> tuple[np.ndarray, np.ndarray]:
    """Near-uniform triangles filling the outline; boundary points stay first and unchanged.

    Triangle's ``Y`` switch forbids Steiner points on the boundary, so the boundary vertices are
    exactly the resampled outline (indices ``0 .. Nb-1``) and their sewn / open flags hold.
    """
    nb = len(boundary.points)
    segments = np.stack([np.arange(nb), (np.arange(nb) + 1) % nb], axis=1)
    return _triangulate_pslg(boundary.points, segments, np.zeros((0, 2)), config)


def _triangulate_pslg(
    boundary: np.ndarray, segments: np.ndarray, holes: np.ndarray, config: GarmentConfig
) -> tuple[np.ndarray, np.ndarray]:
    """Triangle's quality mesh of the region that closed loops of ``segments`` bound.

    Args:
        boundary: Loop vertices, shape ``(Nb, 2)``; they come back first and unchanged.
        segments: Loop edges, shape ``(S, 2)``, indices into ``boundary``.
        holes: One point inside each hole of the region, shape ``(H, 2)``.
        config: ``min_angle``, ``max_area_factor`` and ``edge_length``.

    Returns:
        ``(points (V2, 2), tris (F2, 3))``, triangles counter-clockwise.
    """
    import triangle  # local: only the generator and the re-triangulating loader need it

    nb = len(boundary)
    max_area = config.max_area_factor * config.edge_length**2
    switches = f"pq{config.min_angle:g}a{max_area:.12f}YQ"
    geometry = {"vertices": boundary, "segments": segments}
    if len(holes):
        geometry["holes"] = holes
    out = triangle.triangulate(geometry, switches)
    points = np.asarray(out["vertices"], dtype=np.float64)
    tris = np.asarray(out["triangles"], dtype=np.int64)
    if len(points) < nb or not np.allclose(points[:nb], boundary, atol=_POSITION_ATOL):
        raise GarmentError("triangulation moved boundary vertices")  # Triangle contract broken
    return points, _counter_clockwise(points, tris)


def _signed_areas(points: np.ndarray, tris: np.ndarray) -> np.ndarray:
    a, b, c = points[tris[:, 0]], points[tris[:, 1]], points[tris[:, 2]]
    return 0.5 * ((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))


def _counter_clockwise(points: np.ndarray, tris: np.ndarray) -> np.ndarray:
    tris = tris.copy()
    clockwise = _signed_areas(points, tris) < 0
    tris[clockwise] = tris[clockwise][:, [0, 2, 1]]
    return tris


def _split_sewn_chords(points: np.ndarray, tris: np.ndarray, sewn: np.ndarray):
    """Split interior edges whose two end points are both sewn.

    Such a chord would exist in both layers with the same two (shared) vertices: four faces on
    one edge, or two coincident faces where a triangle has three sewn corners. Inserting its
    midpoint (an unshared interior vertex) removes both faults.

    Returns:
        ``(points (V2', 2), tris (F2', 3), sewn (V2',))``.
    """
    points, tris, sewn = points.copy(), tris.copy(), sewn.copy()
    while True:
        unique, inverse, counts = _unique_edges(tris, len(points))
        chords = np.flatnonzero((counts == 2) & sewn[unique[:, 0]] & sewn[unique[:, 1]])
        if len(chords) == 0:
            return points, tris, sewn
        a, b = unique[chords[0]]
        faces = np.flatnonzero(inverse == chords[0]) % len(tris)
        m = len(points)
        points = np.vstack([points, 0.5 * (points[a] + points[b])])
        sewn = np.append(sewn, False)
        new = []
        for f in faces:
            tri = tris[f]
            k = int(np.flatnonzero((tri != a) & (tri != b))[0])
            apex, p, q = tri[k], tri[(k + 1) % 3], tri[(k + 2) % 3]  # p -> q is the chord, CCW
            new += [[apex, p, m], [apex, m, q]]
        tris = np.vstack([np.delete(tris, faces, axis=0), np.array(new, dtype=np.int64)])


def _consistent_layer_gap(xy: np.ndarray, height: np.ndarray, faces: np.ndarray, ratio: float) -> float:
    """The gap with ``gap == ratio * mean edge length`` once vertices sit at ``z = gap * height``.

    The simulator sets its self-contact distance to ``ratio * mean edge`` of the rest mesh; the
    edges that climb from a layer to a seam get longer with the gap, so solve for it (a
    contraction: fixed-point iteration converges).

    Args:
        xy: Flat positions, shape ``(V, 2)``.
        height: Per-vertex height in units of the gap (0 back, 0.5 seam, 1 front), shape ``(V,)``.
        faces: Triangles, shape ``(F, 3)``.
        ratio: ``GarmentConfig.layer_gap_ratio``.
    """
    edges = _unique_edges(faces, len(xy))[0]
    planar = np.sum((xy[edges[:, 0]] - xy[edges[:, 1]]) ** 2, axis=1)
    rise = (height[edges[:, 0]] - height[edges[:, 1]]) ** 2
    gap = ratio * float(np.sqrt(planar).mean())
    for _ in range(_GAP_ITERATIONS):
        new = ratio * float(np.sqrt(planar + gap**2 * rise).mean())
        if abs(new - gap) <= _GAP_RTOL * gap:
            return new
        gap = new
    return gap


@dataclass(frozen=True)
class _TwoLayers:
    vertices: np.ndarray  # (V, 3)
    faces: np.ndarray  # (F, 3)
    side: np.ndarray  # (V,) +1 front, -1 back, 0 seam
    front_of: np.ndarray  # (V2,) 2D vertex -> front-layer vertex (== itself where sewn)
    layer_gap: float


def _two_layers(points: np.ndarray, tris: np.ndarray, sewn: np.ndarray, gap_ratio: float) -> _TwoLayers:
    """Back layer = every 2D vertex (indices kept), front layer = copies of the unsewn ones.

    The front layer sits ``gap = gap_ratio * mean edge`` above the back one, seams half-way.
    """
    n2 = len(points)
    front_of = np.arange(n2)
    unsewn = np.flatnonzero(~sewn)
    front_of[unsewn] = n2 + np.arange(len(unsewn))
    side = np.concatenate([np.where(sewn, 0, -1), np.ones(len(unsewn), dtype=np.int64)])
    xy = np.vstack([points, points[unsewn]])
    back_faces = tris[:, [0, 2, 1]]  # clockwise seen from +z: normals point down (-z)
    front_faces = front_of[tris]  # counter-clockwise: normals point up (+z)
    faces = np.vstack([back_faces, front_faces])
    height = 0.5 * (1.0 + side)
    layer_gap = _consistent_layer_gap(xy, height, faces, gap_ratio)
    return _TwoLayers(
        vertices=np.column_stack([xy, layer_gap * height]),
        faces=faces,
        side=side,
        front_of=front_of,
        layer_gap=layer_gap,
    )


def _canonical(xy: np.ndarray, side: np.ndarray) -> np.ndarray:
    """(u, v, side) with u, v the position normalised over the pattern's bounding box."""
    low, high = xy.min(axis=0), xy.max(axis=0)
    uv = (xy - low) / np.maximum(high - low, _POSITION_ATOL)
    return np.column_stack([uv, side]).astype(np.float32)


def _within(xy: np.ndarray, point: np.ndarray, radius: float) -> np.ndarray:
    return np.flatnonzero(np.linalg.norm(xy - point, axis=1) <= radius).astype(np.int64)


def _generated_labels(
    boundary: _Boundary, layers: _TwoLayers, config: GarmentConfig
) -> dict[str, np.ndarray]:
    xy = layers.vertices[:, :2]
    radius = config.landmark_radius_ratio * config.edge_length

    def both_layers(idx2d: np.ndarray) -> np.ndarray:
        return np.unique(np.concatenate([idx2d, layers.front_of[idx2d]])).astype(np.int64)

    cuff_tag = "armhole" if "right_armhole" in boundary.members else "cuff"
    neck = np.concatenate([boundary.members["right_neck"], boundary.members["left_neck"]])
    return {
        "left_shoulder": _within(xy, boundary.corners["left_shoulder"], radius),
        "right_shoulder": _within(xy, boundary.corners["right_shoulder"], radius),
        "left_cuff": both_layers(boundary.members[f"left_{cuff_tag}"]),
        "right_cuff": both_layers(boundary.members[f"right_{cuff_tag}"]),
        "left_hem": _within(xy, boundary.corners["left_hem"], radius),
        "right_hem": _within(xy, boundary.corners["right_hem"], radius),
        "collar": both_layers(neck),
    }


def generate_garment(
    style: str,
    params: Mapping[str, float],
    config: GarmentConfig | None = None,
    *,
    name: str | None = None,
    garment_id: int | None = None,
    split: str | None = None,
) -> Garment:
    """Build the two-layer flat mesh of one top.

    Args:
        style: One of :data:`STYLES`.
        params: Shape parameters as :func:`sample_params` returns them (metres, degrees).
        config: Resolution and tolerances; defaults to ``GarmentConfig()``.
        name: Defaults to ``"<style>-<id>"`` (or the style alone).
        garment_id: Registry id, stored on the garment.
        split: ``"train"`` / ``"unseen"``; defaults to the id's split, else ``"train"``.

    Returns:
        A :class:`Garment` with ``V = 2 * V2 - S`` vertices (``V2`` pattern vertices, ``S`` of
        them on sewn seams), every :data:`LANDMARKS` label and ``canonical`` (u, v, side).
    """
    config = config or GarmentConfig()
    if split is None:
        split = split_of_id(garment_id, config) if garment_id is not None else "train"
    if split not in _SPLITS:
        raise GarmentError(f"a generated garment's split is one of {_SPLITS}, got {split!r}")
    boundary = _resample_outline(_outline_pieces(style, params), config.edge_length)
    fault = _outline_fault(boundary, config)
    if fault:
        raise GarmentError(f"{style} with parameters {dict(params)}: {fault}")
    points, tris = _triangulate(boundary, config)
    sewn = np.zeros(len(points), dtype=bool)
    sewn[: len(boundary.points)] = boundary.sewn
    points, tris, sewn = _split_sewn_chords(points, tris, sewn)
    # centre the pattern's bounding box on the origin (the loader does the same)
    offset = 0.5 * (points.min(axis=0) + points.max(axis=0))
    points = points - offset
    boundary = replace(
        boundary,
        points=boundary.points - offset,
        corners={key: corner - offset for key, corner in boundary.corners.items()},
    )
    layers = _two_layers(points, tris, sewn, config.layer_gap_ratio)
    if name is None:
        name = style if garment_id is None else f"{style}-{garment_id:04d}"
    return Garment(
        name=name,
        vertices=layers.vertices.astype(np.float32),
        faces=layers.faces.astype(np.int32),
        canonical=_canonical(layers.vertices[:, :2], layers.side),
        labels=_generated_labels(boundary, layers, config),
        garment_id=None if garment_id is None else int(garment_id),
        split=split,
        style=style,
        params={k: float(v) for k, v in params.items()},
    )


# --------------------------------------------------------------------------------------------
# Registry
# --------------------------------------------------------------------------------------------


class GarmentRegistry:
    """The fixed set of 499 procedural tops: ids ``0..449`` train, ``450..498`` unseen.

    ``registry[i]`` builds garment ``i`` on first use and caches it; the same id always gives
    the same mesh for the same config.
    """

    def __init__(self, config: GarmentConfig | None = None) -> None:
        self.config = config or GarmentConfig()
        self._cache: dict[int, Garment] = {}

    def __len__(self) -> int:
        return self.config.num_garments

    def __getitem__(self, garment_id: int) -> Garment:
        split = split_of_id(garment_id, self.config)  # raises the out-of-range error
        garment_id = int(garment_id)
        if garment_id not in self._cache:
            style, params = sample_params(garment_id, self.config)
            self._cache[garment_id] = generate_garment(
                style, params, self.config, garment_id=garment_id, split=split
            )
        return self._cache[garment_id]

    def __iter__(self):
        return (self[i] for i in range(len(self)))

    @property
    def train_ids(self) -> range:
        return range(0, self.config.num_train)

    @property
    def unseen_ids(self) -> range:
        return range(self.config.num_train, self.config.num_garments)

    def ids(self, split: str) -> range:
        """``train_ids`` or ``unseen_ids`` by name."""
        self.config.ranges(split)  # validates the name
        return self.train_ids if split == "train" else self.unseen_ids

    def split_of(self, garment_id: int) -> str:
        return split_of_id(garment_id, self.config)


# --------------------------------------------------------------------------------------------
# Validation
# --------------------------------------------------------------------------------------------


def _face_areas(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    v = vertices.astype(np.float64)
    a, b, c = v[faces[:, 0]], v[faces[:, 1]], v[faces[:, 2]]
    return 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)


def _mean_edge_3d(vertices: np.ndarray, faces: np.ndarray) -> float:
    v = vertices.astype(np.float64)
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    return float(np.linalg.norm(v[e[:, 0]] - v[e[:, 1]], axis=1).mean())


def _degenerate_mask(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Faces with a repeated vertex or (almost) zero area relative to the mesh's edge size."""
    repeated = (faces[:, 0] == faces[:, 1]) | (faces[:, 1] == faces[:, 2]) | (faces[:, 2] == faces[:, 0])
    if repeated.all():
        return repeated
    scale = _mean_edge_3d(vertices, faces[~repeated]) ** 2
    return repeated | (_face_areas(vertices, faces) <= _DEGENERATE_AREA_REL * scale)


def validate_garment(garment: Garment) -> None:
    """Raise :class:`GarmentError` naming the first fault of ``garment``; return quietly if none.

    Checks array shapes, finite values, face indices, degenerate and duplicate faces, label
    indices, and for generated garments (split ``train`` / ``unseen``) every :data:`LANDMARKS`.
    """
    g, who = garment, f"garment {garment.name!r}"
    v, f, c = np.asarray(g.vertices), np.asarray(g.faces), np.asarray(g.canonical)
    if v.ndim != 2 or v.shape[1] != 3 or len(v) == 0:
        raise GarmentError(f"{who}: vertices must have shape (V, 3) with V > 0, got {v.shape}")
    if f.ndim != 2 or f.shape[1] != 3 or len(f) == 0:
        raise GarmentError(f"{who}: faces must have shape (F, 3) with F > 0, got {f.shape}")
    if c.shape != v.shape:
        raise GarmentError(f"{who}: canonical has shape {c.shape}, vertices {v.shape}")
    if not np.issubdtype(f.dtype, np.integer):
        raise GarmentError(f"{who}: faces must be integers, got {f.dtype}")
    if not (np.isfinite(v).all() and np.isfinite(c).all()):
        raise GarmentError(f"{who}: vertices or canonical contain NaN or infinite values")
    if f.min() < 0 or f.max() >= len(v):
        raise GarmentError(f"{who}: face indices span {f.min()}..{f.max()}, valid 0..{len(v) - 1}")
    degenerate = np.flatnonzero(_degenerate_mask(v, f))
    if len(degenerate):
        raise GarmentError(f"{who}: {len(degenerate)} degenerate face(s), first {degenerate[0]}")
    if len(_first_unique_faces(f, len(v))) != len(f):
        raise GarmentError(f"{who}: duplicate faces (same three vertices)")
    for label, idx in g.labels.items():
        idx = np.asarray(idx)
        if len(idx) and (idx.min() < 0 or idx.max() >= len(v)):
            raise GarmentError(f"{who}: label {label!r} indexes outside 0..{len(v) - 1}")
    if g.split in _SPLITS:
        g.require_labels(*LANDMARKS)


# --------------------------------------------------------------------------------------------
# Loader
# --------------------------------------------------------------------------------------------

_OBJ_FACE = re.compile(r"^f\s")


def _polygon_faces_obj(path: Path) -> tuple[int, int]:
    """(number of 'f' lines with other than 3 vertices, line number of the first) of an .obj."""
    count, first = 0, 0
    with open(path, encoding="utf-8", errors="replace") as fh:
        for number, line in enumerate(fh, start=1):
            if _OBJ_FACE.match(line) and len(line.split()) != 4:
                count += 1
                first = first or number
    return count, first


def _polygon_faces_ply(path: Path) -> tuple[int, int]:
    """(number of faces with other than 3 vertices, index of the first) of a .ply."""
    from trimesh.exchange import ply  # private readers: trimesh triangulates before we can look

    with open(path, "rb") as fh:
        elements, is_ascii, _ = ply._parse_header(fh)
        (ply._ply_ascii if is_ascii else ply._ply_binary)(elements, fh)
    data = elements.get("face", {}).get("data")
    if data is None:
        return 0, 0
    if isinstance(data, dict):
        lists = next(iter(data.values()), [])
        sizes = np.array([len(face) for face in lists], dtype=np.int64)
    else:
        field_name = data.dtype.names[0]
        sizes = np.asarray(data[field_name]["f0"], dtype=np.int64)
    bad = np.flatnonzero(sizes != 3)
    return len(bad), int(bad[0]) if len(bad) else 0


def _check_triangular_file(path: Path) -> None:
    """trimesh silently triangulates quads and polygons, so look at the raw file first."""
    suffix = path.suffix.lower()
    if suffix == ".obj":
        count, first = _polygon_faces_obj(path)
        where = f"first on line {first}"
    elif suffix == ".ply":
        try:
            count, first = _polygon_faces_ply(path)
        except Exception:  # an unreadable .ply: trimesh.load below reports it
            return
        where = f"first is face {first}"
    else:
        return  # other formats (stl, off, glb) are checked only after trimesh has loaded them
    if count:
        raise GarmentError(
            f"{path}: {count} face(s) are not triangles ({where}); fcbv needs a triangle mesh "
            "(triangulate it, e.g. in Blender, so the triangulation is yours, not a guess)"
        )


def _read_mesh(path: Path) -> tuple[np.ndarray, np.ndarray]:
    if not path.is_file():
        raise GarmentError(f"{path}: no such garment file")
    _check_triangular_file(path)
    try:
        mesh = trimesh.load(path, force="mesh", process=False)
    except Exception as exc:
        raise GarmentError(f"{path}: trimesh cannot read it ({type(exc).__name__}: {exc})") from exc
    vertices = np.asarray(getattr(mesh, "vertices", np.zeros((0, 3))), dtype=np.float64)
    faces = np.asarray(getattr(mesh, "faces", np.zeros((0, 3))), dtype=np.int64)
    if len(vertices) == 0 or len(faces) == 0:
        raise GarmentError(f"{path}: empty mesh ({len(vertices)} vertices, {len(faces)} faces)")
    if faces.ndim != 2 or faces.shape[1] != 3:
        raise GarmentError(f"{path}: faces are not triangles (shape {faces.shape})")
    bad = np.flatnonzero(~np.isfinite(vertices).all(axis=1))
    if len(bad):
        raise GarmentError(
            f"{path}: {len(bad)} vertex/vertices have NaN or infinite coordinates (first {bad[0]})"
        )
    if faces.min() < 0 or faces.max() >= len(vertices):
        raise GarmentError(
            f"{path}: face indices span {faces.min()}..{faces.max()}, {len(vertices)} vertices"
        )
    return vertices, faces


def _merge_close_vertices(vertices: np.ndarray, tolerance: float) -> np.ndarray:
    """Map old vertex -> new vertex, merging vertices within ``tolerance`` (split UV seams).

    New vertices keep the order of their first occurrence.
    """
    n = len(vertices)
    pairs = np.zeros((0, 2), dtype=np.int64)
    if tolerance > 0:
        pairs = cKDTree(vertices).query_pairs(tolerance, output_type="ndarray")
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    count, component = connected_components(graph, directed=False)
    first = np.full(count, n, dtype=np.int64)
    np.minimum.at(first, component, np.arange(n))
    rank = np.empty(count, dtype=np.int64)
    rank[np.argsort(first)] = np.arange(count)
    return rank[component]


def _clean_mesh(vertices: np.ndarray, faces: np.ndarray, config: GarmentConfig, path: Path):
    """Merge seams, drop degenerate / duplicate faces and unreferenced vertices.

    Returns:
        ``(vertices (V', 3), faces (F', 3), old_to_new (V,))`` with -1 for dropped vertices.
    """
    diagonal = float(np.linalg.norm(vertices.max(axis=0) - vertices.min(axis=0)))
    old_to_merged = _merge_close_vertices(vertices, config.merge_tolerance * diagonal)
    merged = np.zeros((old_to_merged.max() + 1, 3))
    merged[old_to_merged] = vertices  # merged vertices sit within tolerance: any copy will do
    faces = old_to_merged[faces]
    faces = faces[~_degenerate_mask(merged, faces)]
    if len(faces) == 0:
        raise GarmentError(f"{path}: every face is degenerate (zero area or a repeated vertex)")
    faces = faces[_first_unique_faces(faces, len(merged))]  # first copy of each, original order
    used = np.unique(faces)
    merged_to_new = np.full(len(merged), -1, dtype=np.int64)
    merged_to_new[used] = np.arange(len(used))
    return merged[used], merged_to_new[faces], merged_to_new[old_to_merged]


def _check_one_piece(vertices: np.ndarray, faces: np.ndarray, path: Path) -> None:
    """A ``GarmentError`` unless the faces form one connected surface: a file holding several
    meshes (a scene, separate parts) would otherwise be simulated as one garment."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    edges = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]]])
    graph = coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(len(vertices), len(vertices)))
    count, label = connected_components(graph, directed=False)
    if count > 1:
        sizes = np.sort(np.bincount(label[faces[:, 0]], minlength=count))[::-1]
        shown = ", ".join(map(str, sizes[:5])) + (" ..." if count > 5 else "")
        raise GarmentError(f"{path}: {count} separate parts ({shown} faces); fcbv simulates one connected garment "
                           "per file: export the garment alone, or join its parts along their seams")


class GarmentScaleError(GarmentError):
    """A loaded garment's size across is implausible for a top: its file's units need ``scale``."""


class GarmentScaleWarning(UserWarning):
    """The loader chose a file's units itself (from its header or its size); ``scale`` overrides."""


#: Units a file header may state, as (metres per unit, name, spellings).
_UNITS: tuple[tuple[float, str, tuple[str, ...]], ...] = (
    (1.0, "metres", ("m", "meter", "meters", "metre", "metres")),
    (0.1, "decimetres", ("dm", "decimeter", "decimeters", "decimetre", "decimetres")),
    (0.01, "centimetres", ("cm", "centimeter", "centimeters", "centimetre", "centimetres")),
    (0.001, "millimetres", ("mm", "millimeter", "millimeters", "millimetre", "millimetres")),
    (0.0254, "inches", ("in", "inch", "inches")),
    (0.3048, "feet", ("ft", "foot", "feet")),
)
_UNIT_FACTORS = {word: factor for factor, _, words in _UNITS for word in words}
_UNIT_NAMES = {factor: name for factor, name, _ in _UNITS}
#: A comment that states units: ``units: cm``, ``Units = millimetres``, ``unit m``, ``units in mm``.
_UNITS_COMMENT = re.compile(
    r"^units?\b(?:\s*[:=]|\s+in\b)?\s*(" + "|".join(sorted(_UNIT_FACTORS, key=len, reverse=True)) + r")\b",
    re.IGNORECASE,
)
_PLY_HEADER_LINES = 1000  # a .ply header longer than this is not read for units
_OVERRIDE = "pass --scale to override"


def _unit_name(factor: float) -> str:
    """``"centimetres"`` for 0.01, ``"units of 0.005 m"`` for a factor without a name."""
    return _UNIT_NAMES.get(factor, f"units of {factor:g} m")


def _header_comments(path: Path) -> list[str]:
    """Comment texts of a file's header: ``#`` lines before the first vertex of an .obj,
    ``comment`` / ``obj_info`` lines of a .ply header; none for other formats."""
    suffix = path.suffix.lower()
    comments: list[str] = []
    if suffix == ".obj":
        with open(path, encoding="utf-8", errors="replace") as fh:
            for line in fh:
                text = line.strip()
                if text.startswith("#"):
                    comments.append(text[1:].strip())
                elif text[:1] in ("v", "f"):
                    break
    elif suffix == ".ply":
        with open(path, "rb") as fh:
            for _ in range(_PLY_HEADER_LINES):
                words = fh.readline().decode("ascii", errors="replace").split(maxsplit=1)
                if not words or words[0] == "end_header":
                    break
                if words[0] in ("comment", "obj_info") and len(words) > 1:
                    comments.append(words[1].strip())
    return comments


def _header_units(path: Path) -> tuple[float, str] | None:
    """``(metres per unit, the comment)`` of the first header comment that states units."""
    for comment in _header_comments(path):
        match = _UNITS_COMMENT.match(comment)
        if match:
            return _UNIT_FACTORS[match.group(1).lower()], comment
    return None


def _detected_unit(extent: float, config: GarmentConfig) -> float:
    """Metres per unit for a largest extent of ``extent`` file units: metres up to
    ``metre_max_extent``, else the first of ``unit_candidates`` that puts the extent in
    ``metre_extent_range``, else the one that lands nearest it (in log scale)."""
    if extent <= config.metre_max_extent:
        return 1.0
    low, high = config.metre_extent_range
    for factor in config.unit_candidates:
        if low <= extent * factor <= high:
            return factor

    def distance(factor: float) -> float:  # how far, in log units, the result misses the range
        size = math.log(extent * factor)
        return max(math.log(low) - size, size - math.log(high), 0.0)

    return min(config.unit_candidates, key=distance)


def _unit_scale(
    vertices: np.ndarray, scale: float | None, config: GarmentConfig, path: Path
) -> tuple[float, str, str | None]:
    """Metres per file unit, where it came from, and the report of a choice made here.

    Returns:
        ``(factor, source, report)``: ``source`` is ``"given"`` (``scale``), ``"from the header"``
        (a comment stating units, see :func:`_header_units`) or ``"detected"`` (from the extent,
        see :func:`_detected_unit`); ``report`` is ``None`` for a given scale.
    """
    if scale is not None:
        if isinstance(scale, bool) or not isinstance(scale, numbers.Real) or not (math.isfinite(scale) and scale > 0):
            raise GarmentError(f"{path}: scale must be a positive number of metres per unit, got {scale!r}")
        return float(scale), "given", None
    stated = _header_units(path)
    if stated is not None:
        factor, comment = stated
        unit = _unit_name(factor)
        return factor, "from the header", f"{path}: read as {unit} (scale {factor:g}), as its header says ({comment!r}); {_OVERRIDE}"
    extent = float((vertices.max(axis=0) - vertices.min(axis=0)).max())
    factor = _detected_unit(extent, config)
    unit = _unit_name(factor)
    return factor, "detected", f"{path}: {extent:.3g} units across; read as {unit} (scale {factor:g}); {_OVERRIDE}"


def _check_size(flat: np.ndarray, factor: float, source: str, config: GarmentConfig, path: Path) -> None:
    """Raise :class:`GarmentScaleError` unless the flat garment's size across (its largest xy
    extent, metres) lies in ``config.plausible_size_range``."""
    size = float(np.ptp(flat[:, :2], axis=0).max())
    low, high = config.plausible_size_range
    if not low <= size <= high:
        raise GarmentScaleError(
            f"{path}: {size:.3g} m across after scale {factor:g} ({source}); a top is {low:g}-{high:g} m across: "
            "pass --scale METRES_PER_UNIT (0.01 for centimetres, 0.001 for millimetres)"
        )


_AXES = {"x": 0, "y": 1, "z": 2}


def _axis_vector(up_axis: str | Sequence[float], path: Path) -> np.ndarray:
    if isinstance(up_axis, str):
        text = up_axis.strip().lower()
        sign = -1.0 if text.startswith("-") else 1.0
        letter = text.lstrip("+-")
        if letter not in _AXES:
            raise GarmentError(f"{path}: up_axis {up_axis!r} is not one of x, y, z, -x, -y, -z")
        vector = np.zeros(3)
        vector[_AXES[letter]] = sign
        return vector
    vector = np.asarray(up_axis, dtype=np.float64).reshape(-1)
    if vector.shape != (3,) or not np.isfinite(vector).all() or np.linalg.norm(vector) == 0:
        raise GarmentError(f"{path}: up_axis must be an axis name or a non-zero 3-vector, got {up_axis!r}")
    return vector / np.linalg.norm(vector)


def _positive_dominant(vector: np.ndarray) -> np.ndarray:
    """Flip a principal axis so that its largest component is positive (a deterministic sign)."""
    return vector if vector[np.argmax(np.abs(vector))] > 0 else -vector


def _garment_frame(vertices: np.ndarray, up_axis, path: Path) -> np.ndarray:
    """Rotation (rows x, y, z) taking file coordinates to the garment frame.

    z: thinnest principal axis (front-back depth); y: ``up_axis`` made orthogonal to z, or the
    longer remaining principal axis; x = y cross z (a proper rotation, so windings survive).
    """
    centred = vertices - vertices.mean(axis=0)
    _, axes = np.linalg.eigh(centred.T @ centred)  # columns, ascending variance
    depth = _positive_dominant(axes[:, 0])
    if up_axis is None:
        up = _positive_dominant(axes[:, 2])
    else:
        wanted = _axis_vector(up_axis, path)
        up = wanted - (wanted @ depth) * depth
        if np.linalg.norm(up) < 0.5:  # within 30 degrees of the depth axis
            raise GarmentError(f"{path}: up_axis {up_axis!r} runs along the garment's thinnest axis")
        up /= np.linalg.norm(up)
    return np.stack([np.cross(up, depth), up, depth])


def _flatten(local: np.ndarray, faces: np.ndarray, config: GarmentConfig):
    """Squash the depth axis: front side to z = layer_gap, back to 0, mid-plane seams half-way.

    Returns:
        ``(flat (V, 3), side (V,), layer_gap)``.
    """
    depth = local[:, 2] - 0.5 * (local[:, 2].min() + local[:, 2].max())
    half_depth = 0.5 * float(np.ptp(local[:, 2]))
    side = np.where(np.abs(depth) <= config.seam_band_ratio * half_depth, 0, np.sign(depth)).astype(np.int64)
    xy = local[:, :2] - 0.5 * (local[:, :2].min(axis=0) + local[:, :2].max(axis=0))
    height = 0.5 * (1.0 + side)
    layer_gap = _consistent_layer_gap(xy, height, faces, config.layer_gap_ratio)
    return np.column_stack([xy, layer_gap * height]), side, layer_gap


def _orient_outward(flat: np.ndarray, faces: np.ndarray, side: np.ndarray) -> np.ndarray:
    """Flip faces so front-side faces face +z and back-side faces -z in the flat state."""
    faces = faces.copy()
    facing_up = _signed_areas(flat[:, :2], faces) > 0
    face_side = side[faces].sum(axis=1)
    flip = ((face_side > 0) & ~facing_up) | ((face_side < 0) & facing_up)
    faces[flip] = faces[flip][:, [0, 2, 1]]
    return faces


def _boundary_loops(faces: np.ndarray, num_vertices: int) -> list[np.ndarray]:
    """Vertex sets of the boundary loops (edges used by one face), at least 3 vertices each."""
    unique, _, counts = _unique_edges(faces, num_vertices)
    boundary = unique[counts == 1]
    if len(boundary) == 0:
        return []
    graph = coo_matrix((np.ones(len(boundary)), (boundary[:, 0], boundary[:, 1])), shape=(num_vertices,) * 2)
    _, component = connected_components(graph, directed=False)
    on_boundary = np.unique(boundary)
    loops = [on_boundary[component[on_boundary] == c] for c in np.unique(component[on_boundary])]
    return [loop for loop in loops if len(loop) >= 3]


# --------------------------------------------------------------------------------------------
# Re-triangulation of a loaded garment
# --------------------------------------------------------------------------------------------

_SLIVER_AREA_REL = 1e-9  # a projected face smaller than this * size^2 adds nothing to an outline
_ON_BOUNDARY_REL = 1e-6  # an outline segment this close (* size) to a file boundary edge lies on it


def _needs_remesh(flat: np.ndarray, faces: np.ndarray, config: GarmentConfig) -> bool:
    """Whether ``config.remesh`` asks to re-triangulate this flat mesh (``"auto"``: unless at least
    ``remesh_keep_fraction`` of its edges are ``remesh_keep_edge_range`` edge lengths long)."""
    if config.remesh != "auto":
        return config.remesh == "always"
    edges = _unique_edges(faces, len(flat))[0]
    lengths = np.linalg.norm(flat[edges[:, 0]] - flat[edges[:, 1]], axis=1) / config.edge_length
    low, high = config.remesh_keep_edge_range
    return float(np.mean((lengths >= low) & (lengths <= high))) < config.remesh_keep_fraction


def _flat_outline(xy: np.ndarray, faces: np.ndarray, side: np.ndarray, config: GarmentConfig, path: Path):
    """The region the flattened garment covers (the union of its projected faces).

    Each side (faces mostly on the front, mostly on the back) must exist and cover its own
    outline no more than ``max_side_overlap`` times over; holes smaller than one target
    triangle are filled.

    Returns:
        A :class:`shapely.geometry.Polygon`.
    """
    areas = np.abs(_signed_areas(xy, faces))
    size = float(np.ptp(xy, axis=0).max())
    seen = areas > _SLIVER_AREA_REL * size**2
    face_side = side[faces].sum(axis=1)
    for name, on_side in (("front", face_side > 0), ("back", face_side < 0)):
        mine = on_side & seen
        if not mine.any():
            raise GarmentError(
                f"{path}: it has no {name} side when flattened along its thinnest axis, so it is a single sheet, "
                "not a two-layer top (fcbv garments have a front and a back joined at seams)"
            )
        covered = shapely.unary_union([shapely.geometry.Polygon(t) for t in xy[faces[mine]]]).area
        overlap = float(areas[mine].sum() / covered)
        if overlap > config.max_side_overlap:
            raise GarmentError(
                f"{path}: flattened along its thinnest axis, its {name} side covers its own outline {overlap:.2f} times "
                f"over (max_side_overlap = {config.max_side_overlap:g}): the mesh folds over itself, which no flat "
                "state can hold; pass up_axis if the orientation is wrong, else lay the garment flat in a modelling tool first"
            )
    region = shapely.unary_union([shapely.geometry.Polygon(t) for t in xy[faces[seen]]])
    if isinstance(region, shapely.geometry.MultiPolygon):
        parts = sorted((p.area for p in region.geoms), reverse=True)
        raise GarmentError(
            f"{path}: flattened, it falls apart into {len(parts)} regions ({', '.join(f'{a:.3g}' for a in parts[:4])} m^2) "
            "joined only by faces seen edge-on; fcbv needs one flat garment"
        )
    holes = [ring for ring in region.interiors if shapely.geometry.Polygon(ring).area > config.edge_length**2]
    return shapely.geometry.Polygon(region.exterior, holes)


def _runs(flags: np.ndarray, lengths: np.ndarray, min_length: float) -> list[tuple[int, int, bool]]:
    """Maximal runs of equal ``flags`` around a closed loop of segments, as ``(first, count, flag)``;
    a run shorter than ``min_length`` takes its neighbours' flag (the shortest first), except the
    last sewn (True) run."""
    flags = flags.copy()
    while True:
        n = len(flags)
        change = np.flatnonzero(flags != np.roll(flags, 1))
        if len(change) == 0:
            return [(0, n, bool(flags[0]))]
        bounds = np.append(change, change[0] + n)
        runs = [(int(a), int(b - a), bool(flags[a % n])) for a, b in zip(bounds[:-1], bounds[1:])]
        sewn_runs = sum(flag for _, _, flag in runs)
        short = [
            (lengths[np.arange(a, a + k) % n].sum(), a, k, flag)
            for a, k, flag in runs
            if lengths[np.arange(a, a + k) % n].sum() < min_length and not (flag and sewn_runs == 1)
        ]
        if not short:
            return runs
        _, a, k, flag = min(short)
        flags[np.arange(a, a + k) % n] = not flag


def _corner_split(points: np.ndarray, max_turn_deg: float, min_length: float) -> list[np.ndarray]:
    """Split a polyline ``(k, 2)`` at the interior points where it turns more than
    ``max_turn_deg``, sharpest first, skipping a corner closer than ``min_length`` (along the
    line) to an end or a corner already kept."""
    d = np.diff(points, axis=0)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(d, axis=1))])
    heading = np.arctan2(d[:, 1], d[:, 0])
    turn = np.abs((np.diff(heading) + np.pi) % (2 * np.pi) - np.pi)
    cuts = [0, len(points) - 1]
    for k in np.argsort(-turn):
        if turn[k] <= math.radians(max_turn_deg):
            break
        if np.min(np.abs(arc[cuts] - arc[k + 1])) >= min_length:
            cuts.append(int(k + 1))
    cuts.sort()
    return [points[a : b + 1] for a, b in zip(cuts[:-1], cuts[1:])]


def _ring_pieces(ring: np.ndarray, openings, size: float, config: GarmentConfig) -> list[_Piece]:
    """A closed outline ring ``(N, 2)`` (no closing point) as sewn and open pieces.

    A segment lies on an opening when it runs along a boundary edge of the file's mesh
    (``openings``, their projection); seams are the rest of the outline, where the flattened
    garment folds from front to back.
    """
    n = len(ring)
    nxt = np.roll(ring, -1, axis=0)
    lengths = np.linalg.norm(nxt - ring, axis=1)
    on_opening = shapely.distance(openings, shapely.points(0.5 * (ring + nxt))) <= _ON_BOUNDARY_REL * size
    pieces: list[_Piece] = []
    min_length = config.min_opening_ratio * config.edge_length
    for first, count, sewn in _runs(~on_opening, lengths, min_length):
        run = ring[np.arange(first, first + count + 1) % n]
        line = shapely.geometry.LineString(run).simplify(config.outline_simplify_ratio * config.edge_length)
        for part in _corner_split(np.asarray(line.coords), config.outline_corner_deg, min_length):
            pieces.append(_Piece(part, sewn, "seam" if sewn else "opening"))
    return pieces


def _remesh(xy: np.ndarray, faces: np.ndarray, side: np.ndarray, config: GarmentConfig, path: Path) -> _TwoLayers:
    """Re-triangulate a flattened garment at ``edge_length``, as the generator builds a top.

    The outline (see :func:`_flat_outline`) is split into openings and seams (see
    :func:`_ring_pieces`) and resampled at the edge length; Triangle fills it, and the two layers
    are built from that one triangulation, sharing the seam vertices (:func:`_two_layers`).

    Args:
        xy: Flat positions of the file's (cleaned) vertices, shape ``(V, 2)``, metres.
        faces: Its triangles, shape ``(F, 3)``.
        side: Its vertices' sides, shape ``(V,)``: +1 front, -1 back, 0 seam.
    """
    region = _flat_outline(xy, faces, side, config, path)
    unique, _, counts = _unique_edges(faces, len(xy))
    rim = unique[counts == 1]
    openings = shapely.geometry.MultiLineString([xy[e] for e in rim]) if len(rim) else shapely.geometry.MultiLineString()
    size = float(np.ptp(xy, axis=0).max())
    rings = [region.exterior, *region.interiors]
    chunks, sewn, segments, start = [], [], [], 0
    for ring in rings:
        pieces = _ring_pieces(np.asarray(ring.coords)[:-1], openings, size, config)
        points, flags, _ = _resample_pieces(pieces, config.edge_length)
        chunks.append(points)
        sewn.append(flags)
        k = np.arange(len(points))
        segments.append(start + np.stack([k, (k + 1) % len(points)], axis=1))
        start += len(points)
    boundary = np.concatenate(chunks)
    if not np.concatenate(sewn).any():
        raise GarmentError(
            f"{path}: its whole flattened outline is open (the file's boundary edges), so no seam joins front and back: "
            "a single sheet, not a two-layer top"
        )
    resampled = shapely.geometry.Polygon(chunks[0], chunks[1:])
    if not resampled.is_valid:
        raise GarmentError(
            f"{path}: its flattened outline comes closer to itself than one edge ({config.edge_length:g} m; "
            f"{shapely.validation.explain_validity(resampled)}); a smaller --sim.garments.edge_length resolves it"
        )
    holes = np.array([shapely.geometry.Polygon(r).representative_point().coords[0] for r in region.interiors]).reshape(-1, 2)
    points, tris = _triangulate_pslg(boundary, np.concatenate(segments), holes, config)
    flags = np.zeros(len(points), dtype=bool)
    flags[: len(boundary)] = np.concatenate(sewn)
    points, tris, flags = _split_sewn_chords(points, tris, flags)
    return _two_layers(points, tris, flags, config.layer_gap_ratio)


def _nearest_on_layer(xy: np.ndarray, side: np.ndarray, targets_xy: np.ndarray, target_side: np.ndarray) -> np.ndarray:
    """For each target point, the nearest vertex that its layer holds.

    Args:
        xy, side: Vertices of a two-layer garment, shapes ``(V, 2)`` and ``(V,)``.
        targets_xy, target_side: Points and their sides, ``(T, 2)`` and ``(T,)``; a front point
            (+1) maps to a front or seam vertex, a back point (-1) to a back or seam vertex, a
            seam point (0) to any vertex.

    Returns:
        Vertex indices, shape ``(T,)``, int64.
    """
    found = np.zeros(len(targets_xy), dtype=np.int64)
    for layer in (-1, 0, 1):
        wanted = target_side == layer
        if not wanted.any():
            continue
        pool = np.flatnonzero(side * layer >= 0) if layer else np.arange(len(xy))
        found[wanted] = pool[cKDTree(xy[pool]).query(targets_xy[wanted])[1]]
    return found


def _derived_labels(flat: np.ndarray, faces: np.ndarray, config: GarmentConfig) -> dict[str, np.ndarray]:
    """Landmarks read off the boundary loops of a loaded garment (see docs/garments.md)."""
    loops = _boundary_loops(faces, len(flat))
    if len(loops) < 2:
        return {}
    xy = flat[:, :2]
    radius = config.landmark_radius_ratio * _mean_edge_3d(flat, faces)
    centroids = np.array([xy[loop].mean(axis=0) for loop in loops])
    order = list(np.argsort(centroids[:, 1]))  # by height, hem first
    hem, collar = loops[order[0]], loops[order[-1]]
    labels = {"collar": collar.astype(np.int64)}
    rest = order[1:-1]
    if rest:
        by_x = sorted(rest, key=lambda k: centroids[k, 0])  # the lateral extremes are the cuffs
        if centroids[by_x[0], 0] < 0:
            labels["left_cuff"] = loops[by_x[0]].astype(np.int64)
        if centroids[by_x[-1], 0] > 0:
            labels["right_cuff"] = loops[by_x[-1]].astype(np.int64)
    hem_xy = xy[hem]
    low_y = hem_xy[:, 1].min()
    for name, x_extreme in (("left", hem_xy[:, 0].min()), ("right", hem_xy[:, 0].max())):
        corner = hem[np.argmin(np.linalg.norm(hem_xy - [x_extreme, low_y], axis=1))]
        labels[f"{name}_hem"] = _within(xy, xy[corner], radius)
        # shoulder tip: the top-most vertex straight above the hem corner (side seam line)
        column = np.flatnonzero(np.abs(xy[:, 0] - xy[corner, 0]) <= radius)
        tip = column[np.argmax(xy[column, 1])]
        labels[f"{name}_shoulder"] = _within(xy, xy[tip], radius)
    return labels


def _user_labels(
    labels: Mapping[str, Sequence[int]], old_to_new: np.ndarray, to_output: np.ndarray, path: Path
) -> dict[str, np.ndarray]:
    """User labels index the file's vertices (as trimesh reads them); map them through the
    clean-up (``old_to_new``, -1 for a dropped vertex) and then to the output mesh (``to_output``:
    cleaned vertex -> garment vertex)."""
    mapped = {}
    for label, idx in labels.items():
        idx = np.asarray(idx, dtype=np.int64).reshape(-1)
        if len(idx) and (idx.min() < 0 or idx.max() >= len(old_to_new)):
            raise GarmentError(
                f"{path}: label {label!r} indexes outside the file's 0..{len(old_to_new) - 1} vertices"
            )
        new = old_to_new[idx]
        mapped[label] = np.unique(to_output[new[new >= 0]])
    return mapped


def load_garment(
    path: str | Path,
    config: GarmentConfig | None = None,
    *,
    scale: float | None = None,
    up_axis: str | Sequence[float] | None = None,
    labels: Mapping[str, Sequence[int]] | None = None,
    name: str | None = None,
) -> Garment:
    """Load a garment mesh (.obj, .ply, or anything trimesh reads) into the flat two-side state.

    Args:
        path: The mesh file (CLOTH3D tops are .obj, y up, metres).
        config: Tolerances and the layer-gap ratio; defaults to ``GarmentConfig()``.
        scale: Metres per file unit (0.01 for centimetres); ``None`` honours a header comment
            that states units (``# units: cm`` in an .obj, ``comment units mm`` in a .ply), else
            detects metres / cm / mm from the extent, and reports the choice as a
            :class:`GarmentScaleWarning`.
        up_axis: The file's hem-to-collar direction (``"y"``, ``"-z"``, or a 3-vector);
            recommended (``"y"`` for CLOTH3D), since without it the longer principal axis is
            used, which for a T-pose top runs along the sleeves.
        labels: Landmark name -> indices of the file's vertices (as ``trimesh.load(path,
            process=False)`` numbers them); they win over derived landmarks.
        name: Defaults to the file name without extension.

    Returns:
        A :class:`Garment` with ``split="external"``, ``style="mesh"``; labels derived from the
        boundary loops where possible (missing ones are omitted).

    Raises:
        GarmentError: missing file, unreadable or empty mesh, non-triangular faces, NaN / inf
            vertices, only degenerate faces, more than ``config.max_faces`` triangles, bad
            ``scale`` / ``up_axis`` / ``labels``.
        GarmentScaleError: the flat garment's size across (metres) lies outside
            ``config.plausible_size_range``; the message gives the size and the scale used.
    """
    config = config or GarmentConfig()
    path = Path(path)
    raw_vertices, raw_faces = _read_mesh(path)
    if len(raw_faces) > config.max_faces:
        raise GarmentError(
            f"{path}: {len(raw_faces):,} triangles, more than the loader takes (max_faces = {config.max_faces:,}; a "
            f"procedural top at the simulator's resolution has 2,000-6,500). Decimate it first (trimesh's "
            f"simplify_quadric_decimation, Blender's Decimate modifier) or raise --sim.garments.max_faces"
        )
    vertices, faces, old_to_new = _clean_mesh(raw_vertices, raw_faces, config, path)
    _check_one_piece(vertices, faces, path)
    factor, source, report = _unit_scale(vertices, scale, config, path)
    vertices = vertices * factor
    frame = _garment_frame(vertices, up_axis, path)
    local = (vertices - vertices.mean(axis=0)) @ frame.T
    flat, side, layer_gap = _flatten(local, faces, config)
    _check_size(flat, factor, source, config, path)
    if report is not None:
        warnings.warn(report, GarmentScaleWarning, stacklevel=2)
    faces = _orient_outward(flat, faces, side)
    params = {"scale": factor, "file_vertices": float(len(flat)), "remeshed": 0.0}
    to_output = np.arange(len(flat))
    if _needs_remesh(flat, faces, config):
        remeshed = _remesh(flat[:, :2], faces, side, config, path)
        to_output = _nearest_on_layer(remeshed.vertices[:, :2], remeshed.side, flat[:, :2], side)
        flat, faces, side, layer_gap = remeshed.vertices, remeshed.faces, remeshed.side, remeshed.layer_gap
        params["remeshed"] = 1.0
    found = _derived_labels(flat, faces, config)
    if labels:
        found.update(_user_labels(labels, old_to_new, to_output, path))
    return Garment(
        name=name or path.stem,
        vertices=flat.astype(np.float32),
        faces=faces.astype(np.int32),
        canonical=_canonical(flat[:, :2], side),
        labels=found,
        garment_id=None,
        split="external",
        style="mesh",
        params={**params, "layer_gap": layer_gap},
    )
