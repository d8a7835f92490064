"""What fills FCBV-Net's feature channels: the frozen F_feat in the frame the camera gave, and
the two ablations (random-init F_feat, coordinates only)."""

from __future__ import annotations

from pathlib import Path

import lightning as L
import numpy as np
import pytest
import torch

from fcbv.data.augment import AugmentConfig
from fcbv.data.datamodule import TransitionConfig, transition_item
from fcbv.models.features import FeatureExtractor, export_features
from fcbv.models.fcbv_net import CoordinateFeatures, FCBVNet
from fakes import camera_consistent_transitions, fake_batch, fake_transitions, tiny_net, tiny_network

SIZE = 192


@pytest.fixture(scope="module")
def features_file(tmp_path_factory) -> Path:
    torch.manual_seed(0)
    return export_features(FeatureExtractor(tiny_network(out=16)), tmp_path_factory.mktemp("f") / "f_feat.pt")


def decoder_features(model: FCBVNet, batch: dict[str, torch.Tensor]) -> torch.Tensor:
    """The per-point features that reach the decoder (``X_in`` past its colour channels)."""
    seen = []
    handle = model.features.register_forward_hook(lambda module, args, out: seen.append(out))
    with torch.no_grad():
        model.eval().forward_batch(batch)
    handle.remove()
    return seen[0]


def item_pair(seed: int = 3) -> tuple[dict, dict]:
    """One transition loaded with and without the augmentation (same subsample of points)."""
    data = camera_consistent_transitions(4)
    config = TransitionConfig(heatmap_size=SIZE, num_points=48)
    augment = AugmentConfig(rotation=(1.0, 1.0), flip_probability=1.0)  # a turn of 1 rad and both mirrors
    turned = transition_item(data, 0, config, augment, np.random.default_rng(seed))
    plain = transition_item(data, 0, config, None, np.random.default_rng(seed))
    batch = lambda item: {k: v[None] for k, v in item.items()}  # noqa: E731
    return batch(turned), batch(plain)


@pytest.mark.parametrize("frame", ["observed", "augmented"])
def test_an_augmented_cloud_carries_the_features_of_the_observed_cloud(features_file, frame: str) -> None:
    turned, plain = item_pair()
    assert torch.allclose(turned["feature_points"], plain["points"])  # the observed cloud travels beside
    assert not torch.allclose(turned["points"], plain["points"], atol=1e-3)  # and the cloud itself did turn
    model = FCBVNet(str(features_file), net=tiny_net(), features_frame=frame)
    f_turned, f_plain = decoder_features(model, turned), decoder_features(model, plain)
    same = torch.allclose(f_turned, f_plain, atol=1e-5)
    # observed: each point keeps its features under the turn; augmented: F_feat re-reads a turned cloud
    assert same == (frame == "observed")


def test_random_ablation_keeps_the_network_and_draws_new_weights(features_file) -> None:
    trained = FCBVNet(str(features_file), net=tiny_net())
    random = FCBVNet(str(features_file), net=tiny_net(), input_features="random", features_seed=1)
    again = FCBVNet(str(features_file), net=tiny_net(), input_features="random", features_seed=1)
    a, b, c = (dict(m.features.extractor.named_parameters()) for m in (trained, random, again))
    assert a.keys() == b.keys()
    assert any(not torch.equal(a[k], b[k]) for k in a)
    assert all(torch.equal(b[k], c[k]) for k in b)  # seeded
    assert not any(p.requires_grad for p in random.features.parameters())  # frozen like F_feat


def test_xyz_ablation_feeds_centred_coordinates(tmp_path: Path) -> None:
    model = FCBVNet(net=tiny_net(feature_dim=3), input_features="xyz")
    assert isinstance(model.features, CoordinateFeatures)
    batch = fake_batch()
    f = decoder_features(model, batch)
    assert torch.allclose(f, batch["points"] - batch["points"].mean(1, keepdim=True))
    with pytest.raises(ValueError, match="in_channels must be 3 \\+ D = 6"):
        FCBVNet(net=tiny_net(feature_dim=16), input_features="xyz")


@pytest.mark.parametrize("mode", ["random", "xyz"])
def test_ablation_checkpoints_load_alone(features_file, tmp_path: Path, mode: str) -> None:
    torch.manual_seed(0)
    net = tiny_net(feature_dim=3 if mode == "xyz" else 16)
    model = FCBVNet(None if mode == "xyz" else str(features_file), net=net, input_features=mode)
    trainer = L.Trainer(max_steps=1, accelerator="cpu", logger=False, enable_checkpointing=False,
                        enable_progress_bar=False, enable_model_summary=False, limit_val_batches=0)
    items = [{k: v[i] for k, v in fake_batch().items()} for i in range(4)]
    trainer.fit(model, torch.utils.data.DataLoader(items, batch_size=4))
    trainer.save_checkpoint(tmp_path / "m.ckpt")
    loaded = FCBVNet.load_checkpoint(tmp_path / "m.ckpt")
    assert loaded.hparams.input_features == mode
    batch = fake_batch()
    out_a = model.eval()(batch["points"], batch["colors"], batch["pixels"])
    out_b = loaded(batch["points"], batch["colors"], batch["pixels"])
    assert torch.allclose(out_a["q"], out_b["q"], atol=1e-5)


def test_unknown_settings_are_clear_errors(features_file) -> None:
    with pytest.raises(ValueError, match="input_features must be one of"):
        FCBVNet(str(features_file), net=tiny_net(), input_features="pca")
    with pytest.raises(ValueError, match="features_frame must be one of"):
        FCBVNet(str(features_file), net=tiny_net(), features_frame="world")


@pytest.mark.parametrize("overlay,mode,channels", [("fcbv-cpu-random.yaml", "random", 67), ("fcbv-cpu-xyz.yaml", "xyz", 6)])
def test_ablation_overlays_change_only_the_features_and_the_run_folder(overlay: str, mode: str, channels: int, capsys) -> None:
    import yaml

    from fcbv.cli import main

    root = Path(__file__).parents[1] / "configs"
    assert main(["fit", "--config", str(root / "fcbv-cpu.yaml"), "--config", str(root / overlay), "--print_config"]) == 0
    stacked = yaml.safe_load(capsys.readouterr().out)
    assert main(["fit", "--config", str(root / "fcbv-cpu.yaml"), "--print_config"]) == 0
    base = yaml.safe_load(capsys.readouterr().out)
    model, base_model = stacked["model"]["init_args"], base["model"]["init_args"]
    assert model["input_features"] == mode and base_model["input_features"] == "f_feat"
    assert model["net"]["decoder"]["in_channels"] == channels
    assert stacked["data"] == base["data"]
    assert stacked["trainer"]["default_root_dir"] == f"runs/{overlay[:-5]}"
    differs = {k for k in model if model[k] != base_model[k]}
    assert differs <= {"input_features", "features_seed", "net"}


def test_cpu_evaluation_config_parses_with_every_method() -> None:
    import yaml

    from fcbv.eval.evaluate import EvalConfig

    raw = yaml.safe_load((Path(__file__).parents[1] / "configs/eval/cpu.yaml").read_text())
    config = EvalConfig(**{k: v for k, v in raw.items() if k != "sim"})
    names = [m.name for m in config.methods]
    assert set(config.paired_with) <= set(names) and config.max_actions == 8 and config.trials == 20
    assert {m.policy for m in config.methods} == {"fcbv", "sim_sf", "ugm", "random", "oracle"}


def test_place_ceiling_config_runs_the_oracle_with_each_place_rule() -> None:
    import yaml

    from fcbv.eval.evaluate import EvalConfig, make_method

    raw = yaml.safe_load((Path(__file__).parents[1] / "configs/eval/place-ceiling.yaml").read_text())
    config = EvalConfig(**{k: v for k, v in raw.items() if k != "sim"})
    places = [make_method(m, config).place for m in config.methods]
    assert places == [None, "point", "mirror"] and config.paired_with == ["Oracle"]


def test_the_long_overlay_changes_only_the_epochs_and_the_run_folder(capsys) -> None:
    import yaml

    from fcbv.cli import main

    root = Path(__file__).parents[1] / "configs"
    configs = {}
    for name, stack in (("base", ["fcbv-cpu.yaml"]), ("long", ["fcbv-cpu.yaml", "fcbv-cpu-long.yaml"])):
        args = ["fit"] + [a for c in stack for a in ("--config", str(root / c))] + ["--print_config"]
        assert main(args) == 0
        configs[name] = yaml.safe_load(capsys.readouterr().out)
    base, long = configs["base"], configs["long"]
    assert (base["trainer"]["max_epochs"], long["trainer"]["max_epochs"]) == (8, 14)
    assert long["model"] == base["model"] and long["data"] == base["data"]
    assert long["trainer"]["default_root_dir"] == "runs/fcbv-cpu-long"
    assert long["trainer"]["callbacks"][0]["init_args"]["dirpath"] == "runs/fcbv-cpu-long/checkpoints"


def test_primitives_ablation_config_differs_only_in_the_allowed_primitives() -> None:
    import yaml

    from fcbv.policy.select import PolicyConfig

    raw = yaml.safe_load((Path(__file__).parents[1] / "configs/eval/primitives-cpu.yaml").read_text())
    base, ablation = (PolicyConfig(**m["selection"]) for m in raw["methods"])
    assert "pick_place" in base.primitives and ablation.primitives == ("fling", "drag", "done")
    assert {k for k in base.__dict__ if base.__dict__[k] != ablation.__dict__[k]} == {"primitives"}
    assert raw["methods"][0]["checkpoint"] == raw["methods"][1]["checkpoint"] and raw["paired_with"] == [raw["methods"][0]["name"]]


def test_canonical_ablation_reads_the_items_canonical_coordinates_unturned(tmp_path: Path) -> None:
    """Transitions that hold canonical coordinates give items whose ``canonical`` is the same
    subsample as their points, untouched by the augmentation (as F_feat's observed-frame
    features); the ``canonical`` ablation feeds exactly those to the decoder, refuses a batch
    without them, and its checkpoint loads alone."""
    from fcbv.data.shards import present_fields

    data = camera_consistent_transitions(4)
    data["canonical"] = np.random.default_rng(0).random(data["points"].shape).astype(np.float16)
    assert "canonical" in present_fields([data]) and "canonical" not in present_fields([data, fake_transitions(2)])
    config = TransitionConfig(heatmap_size=SIZE, num_points=48)
    augment = AugmentConfig(rotation=(1.0, 1.0), flip_probability=1.0)
    turned = transition_item(data, 1, config, augment, np.random.default_rng(3))
    plain = transition_item(data, 1, config, None, np.random.default_rng(3))
    full = data["points"][1]
    keep = [int(np.flatnonzero((full == p.numpy()).all(axis=1))[0]) for p in plain["points"]]
    assert torch.equal(plain["canonical"], torch.from_numpy(data["canonical"][1][keep].astype(np.float32)))
    assert torch.equal(turned["canonical"], plain["canonical"])
    model = FCBVNet(net=tiny_net(feature_dim=3), input_features="canonical")
    assert model.needs_canonical
    batch = {k: v[None] for k, v in turned.items()}
    assert torch.equal(decoder_features(model, batch), batch["canonical"])
    with pytest.raises(ValueError, match="canonical coordinates"):
        model(batch["points"], batch["colors"], batch["pixels"])
    torch.save({"hyper_parameters": dict(model.hparams), "state_dict": model.state_dict()}, tmp_path / "m.ckpt")
    loaded = FCBVNet.load_checkpoint(tmp_path / "m.ckpt")
    out_a = model.eval()(batch["points"], batch["colors"], batch["pixels"], canonical=batch["canonical"])
    out_b = loaded(batch["points"], batch["colors"], batch["pixels"], canonical=batch["canonical"])
    assert torch.allclose(out_a["q"], out_b["q"], atol=1e-6)


def test_canonical_policy_passes_the_observations_canonical_coordinates() -> None:
    """The torch policy of a ``canonical`` model resamples each observation's canonical
    coordinates with its points and hands them to the network; an observation without them
    (a camera's) is a clear error, and models that do not read them get the three arrays as
    before."""
    from types import SimpleNamespace

    from fcbv.policy.select import PolicyConfig, SelectingPolicy
    from fcbv.policy.torch_backend import TorchBackend

    torch.manual_seed(0)
    model = FCBVNet(net=tiny_net(feature_dim=3), input_features="canonical")
    seen = []
    model.features.register_forward_hook(lambda module, args, out: seen.append(out.clone()))
    backend = TorchBackend(model)
    assert backend.needs_canonical
    rng = np.random.default_rng(1)
    n = 64
    obs = SimpleNamespace(points=rng.uniform(-0.3, 0.3, (n, 3)).astype(np.float32), colors=rng.random((n, 3)).astype(np.float32),
                          pixels=rng.uniform(0, SIZE, (n, 2)).astype(np.float32), canonical=rng.random((n, 3)).astype(np.float32),
                          mask=None)
    policy = SelectingPolicy(backend, PolicyConfig(num_points=32, min_grasp_width=0.0))
    inputs = policy._inputs([obs], [policy.rng(obs)])
    assert len(inputs) == 4
    rows = [int(np.flatnonzero((obs.points == p).all(axis=1))[0]) for p in inputs[0][0]]
    np.testing.assert_array_equal(inputs[3][0], obs.canonical[rows])
    policy.decide([obs])
    assert torch.equal(seen[-1][0], torch.from_numpy(inputs[3][0]))
    with pytest.raises(ValueError, match="canonical coordinates"):
        policy.decide([SimpleNamespace(**{**vars(obs), "canonical": None})])
    xyz = TorchBackend(FCBVNet(net=tiny_net(feature_dim=3), input_features="xyz"))
    assert len(SelectingPolicy(xyz, PolicyConfig(num_points=32))._inputs([obs], [policy.rng(obs)])) == 3
    # an ensemble hands the coordinates to the members that read them, and only to those
    from fcbv.policy.torch_backend import EnsembleBackend

    ensemble = SelectingPolicy(EnsembleBackend([backend, xyz]), PolicyConfig(num_points=32, min_grasp_width=0.0))
    before = len(seen)
    ensemble.decide([obs])
    assert len(seen) == before + 1 and torch.equal(seen[-1][0], torch.from_numpy(inputs[3][0]))
