"""One factory builds every policy by name, for collection and evaluation alike."""

from __future__ import annotations

from pathlib import Path

import pytest

from fakes import trained_checkpoint
from fcbv.data.collect import CollectConfig
from fcbv.data.collect import make_policy as collect_policy
from fcbv.eval.evaluate import EvalConfig, MethodConfig, make_method
from fcbv.policy.exploration import EpsilonMixture, RandomPolicy
from fcbv.policy.factory import ALIASES, NEEDS, POLICY_NAMES, canonical_name, make_policy
from fcbv.policy.oracle import OracleConfig, OraclePolicy
from fcbv.policy.select import PolicyConfig, SelectingPolicy


def test_the_privileged_and_random_policies_need_nothing() -> None:
    assert isinstance(make_policy("oracle"), OraclePolicy)
    assert make_policy("oracle", oracle_place="mirror").place == "mirror"
    assert isinstance(make_policy("random", seed=3), RandomPolicy)
    mixture = make_policy("mixture", epsilon=0.3, oracle=OracleConfig(done_coverage=0.9))
    assert isinstance(mixture, EpsilonMixture) and mixture.epsilon == 0.3
    assert mixture.base.config.done_coverage == 0.9


def test_names_aliases_and_what_each_learned_policy_needs() -> None:
    assert set(NEEDS) <= set(POLICY_NAMES) and canonical_name("model") == "fcbv" == ALIASES["model"]
    with pytest.raises(ValueError, match=r"method 'X': unknown policy 'fcvb'; expected one of oracle, random, mixture, fcbv"):
        make_policy("fcvb", what="method 'X'")
    for name, (field, _) in NEEDS.items():
        with pytest.raises(ValueError, match=f"policy {name} needs {field}"):
            make_policy(name)


def test_a_checkpoint_builds_the_model_policy_with_its_selection_and_random_share(features_file: Path, tmp_path: Path) -> None:
    _, checkpoint = trained_checkpoint(features_file, tmp_path / "m.ckpt")
    plain = make_policy("model", checkpoint=str(checkpoint), selection=PolicyConfig(min_grasp_width=0.3))
    assert isinstance(plain, SelectingPolicy) and plain.config.min_grasp_width == 0.3
    mixed = make_policy("fcbv", checkpoint=str(checkpoint), epsilon=0.5, seed=2)
    assert isinstance(mixed, EpsilonMixture) and isinstance(mixed.base, SelectingPolicy) and mixed.epsilon == 0.5


def test_collection_and_evaluation_build_the_same_policy_for_a_name(features_file: Path, tmp_path: Path) -> None:
    _, checkpoint = trained_checkpoint(features_file, tmp_path / "m.ckpt")
    config = EvalConfig(methods=[MethodConfig("a", "oracle")])
    for name, extra in (("oracle", {}), ("random", {}), ("fcbv", {"checkpoint": str(checkpoint)})):
        collected = collect_policy(CollectConfig(policy=name, epsilon=0.0, **extra))
        evaluated = make_method(MethodConfig("m", name, **extra), config)
        assert type(collected) is type(evaluated), name
    with pytest.raises(ValueError, match="collect: unknown policy 'orcale'"):
        CollectConfig(policy="orcale")
    with pytest.raises(ValueError, match="method 'b': unknown policy 'simsf'"):
        EvalConfig(methods=[{"name": "b", "policy": "simsf"}])

