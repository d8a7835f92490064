"""The numbers of the garment generator, registry and loader: the styles, the shape parameter
ranges of each split (:class:`ParamRanges`), :class:`GarmentConfig` and :func:`split_of_id`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np

from fcbv.config import check_ranges
from fcbv.sim.garments.mesh import _SPLITS, GarmentError


#: Styles drawn for both splits.
SHARED_STYLES: tuple[str, ...] = ("tshirt", "long_sleeve", "tank_top", "crop_top", "tunic")
#: Styles that appear only in the unseen split (a shape family training never shows).
UNSEEN_ONLY_STYLES: tuple[str, ...] = ("batwing",)
#: Every style :func:`generate_garment` understands.
STYLES: tuple[str, ...] = SHARED_STYLES + UNSEEN_ONLY_STYLES

#: ``GarmentConfig.remesh`` values: when the loader re-triangulates a file's flattened outline.
REMESH_MODES: tuple[str, ...] = ("auto", "always", "never")

_SLEEVED_STYLES = ("tshirt", "long_sleeve", "crop_top", "tunic", "batwing")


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


def split_of_id(garment_id: int, config: GarmentConfig | None = None) -> str:
    """``"train"`` for ids ``0 .. num_train-1``, ``"unseen"`` for the next ``num_unseen`` ids."""
    config = config or GarmentConfig()
    if not (isinstance(garment_id, (int, np.integer)) and 0 <= garment_id < config.num_garments):
        raise GarmentError(
            f"garment id {garment_id!r} is out of range; valid ids are 0..{config.num_garments - 1} "
            f"(0..{config.num_train - 1} train, {config.num_train}..{config.num_garments - 1} unseen)"
        )
    return "train" if garment_id < config.num_train else "unseen"
