"""The one rollout loop (fcbv.policy.base.run_steps) that collection, evaluation and pools share."""

from __future__ import annotations


def test_run_steps_is_the_loop_of_an_episode(coarse_config) -> None:
    """One :class:`Step` per executed step until every environment is done or the limit;
    an environment's last step is its Done, and it is inactive after it."""
    from fcbv.policy.base import run_steps
    from fcbv.sim.env import GarmentEnv
    from fcbv.vocabulary import Action

    class DoneSecond:
        name, source = "scripted", "self_supervised"

        def reset(self, env):
            self.env = env

        def act(self, observations):
            env = self.env
            centre = (float(env.camera.config.image_size) / 2,) * 2
            return [Action("done" if env.steps[b] >= 1 or b == 1 else "drag", centre, centre) for b in range(env.num_envs)]

    env = GarmentEnv(coarse_config)
    steps = list(run_steps(env, DoneSecond(), env.reset([0, 1], seed=[0, 1]), max_steps=5))
    assert [s.index for s in steps] == [0, 1]  # both done after two steps, long before the limit
    assert steps[0].active.tolist() == [True, True] and steps[1].active.tolist() == [True, False]
    assert [a.primitive.value for a in steps[0].actions] == ["drag", "done"]
    assert steps[1].observations is steps[0].next_observations and env.done.all()
    assert list(run_steps(env, DoneSecond(), env.reset([0], seed=[0]), max_steps=1))[-1].index == 0


def test_a_policy_of_the_observations_alone_acts_without_the_environment(coarse_config) -> None:
    """A learned policy's ``act`` takes the observations only: run through ``run_steps`` it acts
    as it does called by hand on the same observations, one action each, and a single
    observation still gets a single action."""
    import numpy as np

    from fcbv.policy.base import run_steps
    from fcbv.policy.select import PolicyConfig, SelectingPolicy
    from fcbv.sim.env import GarmentEnv
    from test_policy import FixedBackend

    q = np.random.default_rng(0).normal(size=(4, 50)).astype(np.float32)
    policy = SelectingPolicy(FixedBackend([0, 5, 0, 0], q), PolicyConfig(num_points=50, min_grasp_width=0.0))
    env = GarmentEnv(coarse_config)
    steps = list(run_steps(env, policy, env.reset([0, 3], seed=[0, 1]), max_steps=2))
    assert len(steps) == 2
    for step in steps:
        assert [a.primitive.value for a in step.actions] == ["drag", "drag"]
        assert step.actions == policy.act(list(step.observations)) == policy.act_batch(step.observations)
        assert policy.act(step.observations[1]) == step.actions[1]


def test_a_privileged_policy_reads_the_environment_of_its_reset_only(coarse_config) -> None:
    """The oracle acting through the protocol gives the annotator's actions on the same state;
    before any ``reset`` a privileged policy refuses to act, and a pickled one (a worker's copy)
    carries no environment."""
    import pickle

    import pytest

    from fcbv.policy.base import run_steps
    from fcbv.policy.exploration import EpsilonMixture, RandomPolicy
    from fcbv.policy.oracle import Oracle, OraclePolicy
    from fcbv.sim.env import GarmentEnv

    env = GarmentEnv(coarse_config)
    observations = env.reset([0, 3], seed=[1, 2])
    annotated = Oracle(env).act()
    policy = OraclePolicy()
    with pytest.raises(RuntimeError, match=r"OraclePolicy reads the environment it acts in: call reset\(env\)"):
        policy.act(observations)
    policy.reset(env)
    assert policy.act(observations) == annotated
    assert next(run_steps(env, OraclePolicy(), observations, max_steps=1)).actions == annotated

    mixture = EpsilonMixture(OraclePolicy(), 0.5, seed=3)
    mixture.reset(env)
    assert mixture.base.env is mixture.random.env is env
    copy = pickle.loads(pickle.dumps(mixture))
    with pytest.raises(RuntimeError, match="call reset"):
        copy.act(env.observe())
    random = RandomPolicy(seed=4)
    random.reset(env)
    observed = env.observe()
    drawn = random.act(observed)
    again = pickle.loads(pickle.dumps(random))
    again.reset(env)
    assert again.act(observed) == drawn  # the draws are the episode's, not the policy object's
