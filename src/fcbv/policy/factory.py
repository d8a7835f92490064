"""Every policy by name, in one place: what ``fcbv collect`` runs (``CollectConfig.policy``) and
what ``fcbv evaluate`` compares (``MethodConfig.policy``) are built by :func:`make_policy`, so a
name means the same policy in both.

>>> make_policy("oracle")                                            # privileged annotator
>>> make_policy("fcbv", checkpoint="runs/fcbv-cpu/best.ckpt", epsilon=0.5, seed=2)  # + random actions
>>> make_policy("sim_sf", checkpoint="runs/sim-sf-cpu/best.ckpt", selection=PolicyConfig(min_grasp_width=0.4))

Each returns a :class:`fcbv.policy.base.Policy`: ``reset(env)``, then ``act(observations) ->
list[Action]`` (what :func:`fcbv.policy.base.run_steps` calls); the learned ones are their
:class:`~fcbv.policy.select.SelectingPolicy` itself. Networks are imported only when a learned
policy is built, so the oracle and random actions need no torch.
"""

from __future__ import annotations

from typing import Sequence

from fcbv.policy.base import Policy
from fcbv.policy.exploration import EpsilonMixture, RandomPolicy
from fcbv.policy.oracle import NEEDED_LANDMARKS, OracleConfig, OraclePolicy
from fcbv.policy.select import PolicyConfig

#: The policies :func:`make_policy` builds: the oracle annotator, uniformly random valid actions,
#: the oracle mixed with random actions, FCBV-Net, the Sim-SF baseline, UGM-PolicyTransfer.
POLICY_NAMES: tuple[str, ...] = ("oracle", "random", "mixture", "fcbv", "sim_sf", "ugm")
#: Other spellings: ``model`` is FCBV-Net (the name collection configs use for a self-supervised round).
ALIASES: dict[str, str] = {"model": "fcbv"}
#: What each learned policy reads: a Lightning checkpoint or an F_feat export.
NEEDS: dict[str, tuple[str, str]] = {
    "fcbv": ("checkpoint", "the FCBV-Net checkpoint written by fcbv fit"),
    "sim_sf": ("checkpoint", "a SimSF checkpoint written by fcbv fit"),
    "ugm": ("features", "an F_feat export (fcbv features export)"),
}


def canonical_name(name: str, what: str = "policy") -> str:
    """``name`` with :data:`ALIASES` resolved; a :class:`ValueError` naming ``what`` for an
    unknown one."""
    resolved = ALIASES.get(name, name)
    if resolved not in POLICY_NAMES:
        known = ", ".join([*POLICY_NAMES, *ALIASES])
        raise ValueError(f"{what}: unknown policy {name!r}; expected one of {known}")
    return resolved


def needed_landmarks(name: str) -> tuple[str, ...]:
    """The landmark labels policy ``name`` reads off every garment it acts on: the oracle's
    :data:`~fcbv.policy.oracle.NEEDED_LANDMARKS` for ``oracle`` and ``mixture``, none for the
    others (random actions, the learned policies and UGM's template read no labels of the
    garment in front of them)."""
    return NEEDED_LANDMARKS if canonical_name(name) in ("oracle", "mixture") else ()


def make_policy(
    name: str,
    *,
    checkpoint: str | None = None,
    features: str | None = None,
    selection: PolicyConfig | None = None,
    oracle: OracleConfig | None = None,
    oracle_place: str | None = None,
    epsilon: float = 0.0,
    seed: int = 0,
    device: str = "cpu",
    template_garment: int = 0,
    ensemble: Sequence[str] = (),
    what: str = "policy",
) -> Policy:
    """The policy ``name`` (:data:`POLICY_NAMES` or an alias).

    Args:
        checkpoint: ``fcbv``/``sim_sf``: the trained model.
        features: ``ugm``: the frozen F_feat export.
        selection: ``fcbv``/``sim_sf``: how candidates and pairs are picked; ``ugm``: its
            ``num_points``.
        oracle, oracle_place: ``oracle``/``mixture``: the annotator's settings and where its
            PickPlace may place (see :class:`~fcbv.policy.oracle.OraclePolicy`).
        epsilon: ``mixture``, ``fcbv``, ``sim_sf``: the share of uniformly random actions mixed
            in (0: none; ``mixture`` is the oracle mixed so).
        seed: The random draws' seed (random actions, the mixture, UGM's template).
        device: Where a network runs.
        template_garment: ``ugm``: its flat template garment.
        ensemble: ``fcbv``: more FCBV-Net checkpoints whose scores are averaged with
            ``checkpoint``'s (:class:`~fcbv.policy.torch_backend.EnsembleBackend`).
        what: How errors name the policy (``"method 'FCBV-Net'"``, say).
    """
    name = canonical_name(name, what)
    if name in NEEDS:
        field, meaning = NEEDS[name]
        if not {"checkpoint": checkpoint, "features": features}[field]:
            raise ValueError(f"{what}: policy {name} needs {field}: {meaning}")
    if ensemble and name != "fcbv":
        raise ValueError(f"{what}: ensemble averages FCBV-Net checkpoints; policy {name} takes none")
    selection = selection or PolicyConfig()
    if name == "oracle":
        return OraclePolicy(oracle, place=oracle_place)
    if name == "random":
        return RandomPolicy(seed)
    if name == "mixture":
        return EpsilonMixture(OraclePolicy(oracle, place=oracle_place), epsilon, seed)
    if name == "ugm":
        from fcbv.policy.ugm import UGMPolicyTransfer

        return UGMPolicyTransfer(features, template_garment, selection.num_points, device, seed)
    from fcbv.policy.torch_backend import sim_sf_policy, torch_policy

    model = torch_policy(checkpoint, selection, device, ensemble=ensemble) if name == "fcbv" else sim_sf_policy(checkpoint, selection, device)
    return EpsilonMixture(model, epsilon, seed) if epsilon > 0 else model
