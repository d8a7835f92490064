"""Range checks of the simulator configs: defaults pass, a bad number fails naming class.field."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from fcbv.cli import main
from fcbv.config import check_ranges
from fcbv.policy.depth import SegmentationConfig
from fcbv.sim.camera import CameraConfig
from fcbv.sim.cloth import ClothConfig
from fcbv.sim.coverage import CoverageConfig
from fcbv.sim.crumple import CrumpleConfig
from fcbv.sim.garments import GarmentConfig, ParamRanges
from fcbv.sim.primitives import DragConfig, FlingConfig, PickPlaceConfig, PrimitiveConfig

NAN = float("nan")
INF = float("inf")

CONFIGS = [
    GarmentConfig, ParamRanges, CameraConfig, CrumpleConfig, ClothConfig,
    FlingConfig, DragConfig, PickPlaceConfig, PrimitiveConfig, CoverageConfig, SegmentationConfig,
]

#: Numeric fields without a rule: gravity may point either way, colours and the light direction
#: are any numbers.
UNCHECKED = {
    (ClothConfig, "gravity"),
    (CameraConfig, "table_color"),
    (CameraConfig, "inside_tint"),
    (CameraConfig, "light_direction"),
}


@dataclasses.dataclass
class _Example:
    count: int = 3
    share: float = 0.5
    span: tuple[float, float] = (0.1, 0.2)
    factors: tuple[float, ...] = (0.01, 0.001)


@pytest.mark.parametrize("cls", CONFIGS, ids=lambda cls: cls.__name__)
def test_defaults_pass(cls) -> None:
    cls()


def test_camera_config_from_an_exported_spec() -> None:
    # ONNX exports store asdict(CameraConfig()): tuples come back as lists
    spec = dataclasses.asdict(CameraConfig())
    assert CameraConfig(**spec).num_points == CameraConfig().num_points


CASES = [
    (GarmentConfig, "edge_length", -0.02, "GarmentConfig.edge_length must be > 0, got -0.02"),
    (GarmentConfig, "edge_length", NAN, "GarmentConfig.edge_length must be > 0, got nan"),
    (GarmentConfig, "min_angle", 60.0, "GarmentConfig.min_angle must be >= 0 and < 60, got 60.0"),
    (GarmentConfig, "num_unseen", -1, "GarmentConfig.num_unseen must be >= 0, got -1"),
    (GarmentConfig, "max_sample_tries", 0, "GarmentConfig.max_sample_tries must be >= 1, got 0"),
    (GarmentConfig, "unseen_only_style_prob", 1.5,
     "GarmentConfig.unseen_only_style_prob must be in [0, 1], got 1.5"),
    (GarmentConfig, "metre_extent_range", (1.5, 0.3),
     "GarmentConfig.metre_extent_range must be a (low, high) range with low <= high and both ends > 0, got (1.5, 0.3)"),
    (GarmentConfig, "metre_extent_range", (0.0, 1.5), "GarmentConfig.metre_extent_range must be a (low, high) range"),
    (GarmentConfig, "unit_candidates", (0.01, -0.001), "GarmentConfig.unit_candidates must be > 0, got (0.01, -0.001)"),
    (GarmentConfig, "seam_band_ratio", INF, "GarmentConfig.seam_band_ratio must be in [0, 1], got inf"),
    (ParamRanges, "body_width", (0.5, -0.1), "ParamRanges.body_width must be a (low, high) range"),
    (ParamRanges, "hem_flare", (-0.01, 0.08),
     "ParamRanges.hem_flare must be a (low, high) range with low <= high and both ends >= 0"),
    (CameraConfig, "num_points", -5, "CameraConfig.num_points must be >= 1, got -5"),
    (CameraConfig, "image_size", 0, "CameraConfig.image_size must be >= 1, got 0"),
    (CameraConfig, "fov_deg", 180.0, "CameraConfig.fov_deg must be > 0 and < 180, got 180.0"),
    (CameraConfig, "height", NAN, "CameraConfig.height must be > 0, got nan"),
    (CameraConfig, "max_resample_rounds", -1, "CameraConfig.max_resample_rounds must be >= 0, got -1"),
    (CameraConfig, "ambient", 1.2, "CameraConfig.ambient must be in [0, 1], got 1.2"),
    (CrumpleConfig, "drops", (2, 1),
     "CrumpleConfig.drops must be a (low, high) range with low <= high and both ends >= 0, got (2, 1)"),
    (CrumpleConfig, "drop_height", (0.25, NAN), "CrumpleConfig.drop_height must be a (low, high) range"),
    (CrumpleConfig, "twist_probability", -0.1, "CrumpleConfig.twist_probability must be in [0, 1], got -0.1"),
    (CrumpleConfig, "twist_steps", 0, "CrumpleConfig.twist_steps must be >= 1, got 0"),
    (CrumpleConfig, "speed", 0.0, "CrumpleConfig.speed must be > 0, got 0.0"),
    (ClothConfig, "substeps", 0, "ClothConfig.substeps must be >= 1, got 0"),
    (ClothConfig, "areal_density", -0.2, "ClothConfig.areal_density must be > 0, got -0.2"),
    (ClothConfig, "stretch_compliance", -1e-8, "ClothConfig.stretch_compliance must be >= 0, got -1e-08"),
    (ClothConfig, "max_strain", 1.0, "ClothConfig.max_strain must be > 1, got 1.0"),
    (ClothConfig, "tether_slack", 0.9, "ClothConfig.tether_slack must be >= 1, got 0.9"),
    (ClothConfig, "contact_distance_ratio", NAN, "ClothConfig.contact_distance_ratio must exceed 1/sqrt(3)"),
    (FlingConfig, "lift_speed", 0.0, "FlingConfig.lift_speed must be > 0, got 0.0"),
    (FlingConfig, "min_width", 1.0, "FlingConfig.min_width must be <= max_width (0.9), got 1.0"),
    (FlingConfig, "lay_height", -0.01, "FlingConfig.lay_height must be >= 0, got -0.01"),
    (DragConfig, "speed", -0.3, "DragConfig.speed must be > 0, got -0.3"),
    (PickPlaceConfig, "place_height", NAN, "PickPlaceConfig.place_height must be >= 0, got nan"),
    (PrimitiveConfig, "grasp_radius", 0.0, "PrimitiveConfig.grasp_radius must be > 0, got 0.0"),
    (PrimitiveConfig, "settle_check_interval", 0.0, "PrimitiveConfig.settle_check_interval must be > 0, got 0.0"),
    (CoverageConfig, "cell_size", -0.004, "CoverageConfig.cell_size must be > 0, got -0.004"),
    (CoverageConfig, "reward_alpha", INF, "CoverageConfig.reward_alpha must be > 0, got inf"),
]


@pytest.mark.parametrize(
    "cls, name, value, message", CASES, ids=[f"{c.__name__}.{n}={v!r}" for c, n, v, _ in CASES]
)
def test_bad_value_names_class_and_field(cls, name: str, value, message: str) -> None:
    with pytest.raises(ValueError) as error:
        cls(**{name: value})
    assert message in str(error.value)


def _numeric_fields() -> list[tuple[type, str, object]]:
    """(class, field, its default with nan in place of the first number) for every numeric field."""
    cases = []
    for cls in CONFIGS:
        for f in dataclasses.fields(cls):
            default = getattr(cls(), f.name)
            if (cls, f.name) in UNCHECKED or isinstance(default, bool):
                continue
            if isinstance(default, (int, float)):
                cases.append((cls, f.name, NAN))
            elif isinstance(default, tuple) and default and all(isinstance(v, (int, float)) for v in default):
                cases.append((cls, f.name, (NAN, *default[1:])))
    return cases


@pytest.mark.parametrize("cls, name, value", _numeric_fields(), ids=lambda v: getattr(v, "__name__", str(v)))
def test_every_numeric_field_rejects_nan(cls, name: str, value) -> None:
    with pytest.raises(ValueError, match=rf"^{cls.__name__}\.{name} must "):
        cls(**{name: value})


def test_numeric_field_list_is_complete() -> None:
    fields = {(cls.__name__, name) for cls, name, _ in _numeric_fields()}
    assert len(fields) == 117  # a new numeric field needs its rule, and this count its update
    assert ("SegmentationConfig", "max_edge") in fields and ("SegmentationConfig", "patch_side") in fields
    assert ("CameraConfig", "num_points") in fields and ("ParamRanges", "strap_width") in fields
    assert ("GarmentConfig", "plausible_size_range") in fields and ("GarmentConfig", "max_side_overlap") in fields
    assert ("ClothConfig", "gravity") not in fields and ("CameraConfig", "table_color") not in fields


@pytest.mark.parametrize(
    "changes, rules, message",
    [
        ({"count": 0}, {"count": ">=1"}, "_Example.count must be >= 1, got 0"),
        ({"count": True}, {"count": ">=0"}, "_Example.count must be >= 0, got True"),
        ({"share": -INF}, {"share": "<1"}, "_Example.share must be < 1, got -inf"),
        ({"share": 1.0}, {"share": "<=0.5"}, "_Example.share must be <= 0.5, got 1.0"),
        ({"share": "0.5"}, {"share": "0..1"}, "_Example.share must be in [0, 1], got '0.5'"),
        ({"span": (0.2, 0.1)}, {"span": "range>=0"},
         "_Example.span must be a (low, high) range with low <= high and both ends >= 0, got (0.2, 0.1)"),
        ({"span": (0.1, 0.2, 0.3)}, {"span": "range>0"},
         "_Example.span must be a (low, high) range with low <= high and both ends > 0, got (0.1, 0.2, 0.3)"),
        ({"span": 0.1}, {"span": "range>0"},
         "_Example.span must be a (low, high) range with low <= high and both ends > 0, got 0.1"),
        ({"share": NAN}, {"share": ">=-1e308"}, "_Example.share must be >= -1e308, got nan"),
        ({"factors": (0.01, NAN)}, {"factors": ">0"}, "_Example.factors must be > 0, got (0.01, nan)"),
    ],
)
def test_check_ranges_rules(changes: dict, rules: dict, message: str) -> None:
    config = _Example(**changes)
    with pytest.raises(ValueError) as error:
        check_ranges(config, **rules)
    assert str(error.value) == message


def test_check_ranges_accepts_bounds_and_lists() -> None:
    check_ranges(_Example(count=1, share=0.0, span=[0.0, 0.0]), count=">=1", share="0..1", span="range>=0")
    check_ranges(_Example(share=1.0), share="0..1 and <=1", span="range>0 and <1", factors=">0")


def test_check_ranges_rejects_an_unknown_rule() -> None:
    with pytest.raises(ValueError, match="unknown range rule 'positive'"):
        check_ranges(_Example(), count="positive")


def test_cli_rejects_a_negative_edge_length(tmp_path: Path, capsys) -> None:
    assert main(["sim", "show", "--sim.garments.edge_length", "-0.02", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "GarmentConfig.edge_length must be > 0, got -0.02" in err
    assert "Traceback" not in err
    assert len([line for line in err.splitlines() if line.startswith("fcbv: error")]) == 1


def test_cli_rejects_a_bad_value_in_a_config_file(tmp_path: Path, capsys) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text("crumple:\n  twist_probability: 1.5\n")
    assert main(["sim", "show", "--config", str(path), "--out", str(tmp_path / "x.png")]) == 2
    assert "CrumpleConfig.twist_probability must be in [0, 1], got 1.5" in capsys.readouterr().err
