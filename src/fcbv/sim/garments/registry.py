"""The seeded registry of procedural tops: each id's style and shape parameters, drawn from its
split's ranges (:func:`sample_params`), and :class:`GarmentRegistry`, which builds and caches
the 499 garments.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from fcbv.sim.garments.mesh import Garment, GarmentError
from fcbv.sim.garments.params import SHARED_STYLES, UNSEEN_ONLY_STYLES, GarmentConfig, ParamRanges, split_of_id
from fcbv.sim.garments.procedural import _outline_fault, _outline_pieces, _resample_outline, generate_garment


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


def garment_styles(garment_ids: Sequence[int], settings: GarmentConfig | dict | None = None) -> list[str]:
    """The style of each procedural garment id (``tshirt``, ``long_sleeve``, ...) under
    ``settings``: a :class:`GarmentConfig`, its fields as plain data (a run's or a dataset's
    recorded ``sim.garments``), or ``None`` for the defaults. Each distinct id is drawn once
    (a dataset repeats its garments)."""
    if isinstance(settings, dict):
        settings = dict(settings)
        for split in ("train", "unseen"):
            if isinstance(settings.get(split), dict):
                settings[split] = ParamRanges(**settings[split])
        settings = GarmentConfig(**settings)
    ids = [int(g) for g in garment_ids]
    style = {g: sample_params(g, settings)[0] for g in dict.fromkeys(ids)}
    return [style[g] for g in ids]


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
