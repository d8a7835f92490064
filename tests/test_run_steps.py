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

        def act(self, env, observations):
            centre = (float(env.camera.config.image_size) / 2,) * 2
            return [Action("done" if env.steps[b] >= 1 or b == 1 else "drag", centre, centre) for b in range(env.num_envs)]

    env = GarmentEnv(coarse_config)
    steps = list(run_steps(env, DoneSecond(), env.reset([0, 1], seed=[0, 1]), max_steps=5))
    assert [s.index for s in steps] == [0, 1]  # both done after two steps, long before the limit
    assert steps[0].active.tolist() == [True, True] and steps[1].active.tolist() == [True, False]
    assert [a.primitive.value for a in steps[0].actions] == ["drag", "done"]
    assert steps[1].observations is steps[0].next_observations and env.done.all()
    assert list(run_steps(env, DoneSecond(), env.reset([0], seed=[0]), max_steps=1))[-1].index == 0
