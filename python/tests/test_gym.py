"""The Gymnasium environment: the agent in the planner's seat."""

import pathlib

import pytest

gymnasium = pytest.importorskip("gymnasium")

import tandem  # noqa: E402
from tandem.gym import AssemblyEnv  # noqa: E402

SCENE = pathlib.Path(__file__).resolve().parents[2] / "scenes" / "desktop_assembly.toml"


@pytest.fixture(scope="module")
def scene() -> tandem.Scene:
    return tandem.Scene.load(SCENE)


def play(env, seed, policy):
    obs, info = env.reset(seed=seed)
    total, steps = 0.0, 0
    while True:
        assert env.observation_space.contains(obs)
        obs, reward, terminated, truncated, info = env.step(policy(env, info))
        total += reward
        steps += 1
        if terminated or truncated:
            return total, steps, info, terminated


def planned(env, info):
    return info["planned"]


def test_the_environment_passes_gymnasiums_checker(scene):
    from gymnasium.utils.env_checker import check_env

    check_env(AssemblyEnv(scene, worker="lazy"), skip_render_check=True)


@pytest.mark.parametrize("worker, seed", [("lazy", 1), ("slacking", 3), ("efficient", 0)])
def test_answering_the_planners_choice_is_the_planners_episode(scene, worker, seed):
    env = AssemblyEnv(scene, worker=worker)
    total, steps, info, terminated = play(env, seed, planned)
    ran = scene.run(worker=worker, seed=seed)
    assert terminated and steps >= 1
    assert info["completion_s"] == ran.completion_s
    # The return is minus the completion time, to rounding.
    assert total == pytest.approx(-ran.completion_s, abs=1e-9)


@pytest.fixture(scope="module")
def two_arms(tmp_path_factory) -> tandem.Scene:
    out = tmp_path_factory.mktemp("two_arms") / "line"
    return tandem.Scene.load(tandem.generate(actions=7, robots=2, seed=4, out=out))


def test_with_two_arms_each_idle_robot_is_asked_and_the_planner_is_reproduced(two_arms):
    from gymnasium.utils.env_checker import check_env

    check_env(AssemblyEnv(two_arms, worker="lazy", warm_up=1), skip_render_check=True)
    env = AssemblyEnv(two_arms, worker="slacking", warm_up=1)
    n, r = len(env.actions), two_arms.robots
    assert r == 2 and env.observation_space.shape == (6 * n + 2 * r + 2,)
    flags = env._robot_flags  # whose point it is, one-hot
    assert flags == slice(6 * n + 1, 6 * n + 1 + r)
    remaining = slice(flags.stop, flags.stop + r)  # each robot's job still to go, s
    asked, other_busy = set(), False
    obs, info = env.reset(seed=1)
    total = 0.0
    while True:
        asked.add(info["robot"])
        assert obs[flags].tolist() == [float(k == info["robot"]) for k in range(r)]
        # The robot asked is idle; the other may be at work, and then its remaining time shows.
        assert obs[remaining][info["robot"]] == 0.0
        other_busy |= bool(obs[remaining][1 - info["robot"]] > 0.0)
        obs, reward, terminated, truncated, info = env.step(info["planned"])
        total += reward
        if terminated or truncated:
            break
    ran = two_arms.run(worker="slacking", seed=1, warm_up=1)
    assert terminated and asked == {0, 1} and other_busy
    assert info["completion_s"] == ran.completion_s
    assert total == pytest.approx(-ran.completion_s, abs=1e-9)
    assert info["robot"] is None and obs[flags].sum() == 0


def test_the_same_seed_and_answers_give_the_same_episode(scene):
    env = AssemblyEnv(scene, worker="natural")
    wait = lambda env, info: env.action_space.n - 1  # noqa: E731
    a = play(env, 5, wait)
    b = play(env, 5, wait)
    assert a[:2] == b[:2] and a[2]["completion_s"] == b[2]["completion_s"]
    first, _ = env.reset(seed=5)
    again, _ = env.reset(seed=5)
    assert (first == again).all()
    assert a[3]
    # Another seed, another episode.
    assert play(env, 6, wait)[2]["completion_s"] != a[2]["completion_s"]


def test_a_choice_the_robot_cannot_start_is_waiting_and_said_to_be(scene):
    # Beside the efficient worker on seed 0 the robot sent for the label at the first plan
    # saves time: the hood waits for the label.
    env = AssemblyEnv(scene, worker="efficient")
    hood = env.actions.index("hood")  # only the person closes the hood
    wait = env.action_space.n - 1
    _, info = env.reset(seed=0)
    assert info["action_mask"][hood] == 0

    def first_then_planner(first):
        steps = []
        obs, info = env.reset(seed=0)
        action = first
        while True:
            obs, reward, terminated, truncated, info = env.step(action)
            steps.append((obs.tolist(), reward, info.get("invalid")))
            if terminated or truncated:
                return steps, info["completion_s"]
            action = info["planned"]

    invalid, waited = first_then_planner(hood), first_then_planner(wait)
    assert invalid[0][0][2] is True and waited[0][0][2] is False
    # Otherwise the same episode: the invalid answer was a wait.
    assert [s[:2] for s in invalid[0]] == [s[:2] for s in waited[0]]
    assert invalid[1] == waited[1]
    # And waiting at the start is not what the planner would have done.
    assert first_then_planner(info["planned"])[1] != waited[1]


def test_the_last_observation_is_what_the_belief_knew_at_the_end(scene):
    env = AssemblyEnv(scene, worker="lazy")
    obs, info = env.reset(seed=1)
    terminated = False
    while not terminated:
        obs, _, terminated, truncated, info = env.step(info["planned"])
        assert not truncated
    n = len(env.actions)
    assert env.observation_space.contains(obs)
    states = obs[: 5 * n].reshape(n, 5)
    assert states[:, 4].sum() == n  # seen done, every one
    assert abs(obs[-1] - info["completion_s"]) < 0.05


def test_the_observation_is_the_beliefs(scene):
    env = AssemblyEnv(scene, worker="lazy")
    obs, info = env.reset(seed=1)
    n = len(env.actions)
    states = obs[: 5 * n].reshape(n, 5)
    # At the start nothing is done; the motherboard's parts and the label may start.
    assert (states.sum(axis=1) == 1).all()
    assert states[:, 4].sum() == 0
    enabled = [env.actions[i] for i in range(n) if states[i, 1] == 1]
    assert set(enabled) >= {"fan", "memory", "tape", "label"}
    assert "hood" not in enabled
    # The one robot's point, the robot idle; then, once the person is seen at an action, its
    # one-hot and the belief's remaining seconds of it.
    assert obs.shape == (6 * n + 4,)
    assert (obs[6 * n + 1], obs[6 * n + 2]) == (1.0, 0.0)
    while info["robot"] is not None and obs[5 * n : 6 * n].sum() == 0:
        obs, _, terminated, truncated, info = env.step(info["planned"])
    assert obs[5 * n : 6 * n].sum() == 1 and obs[6 * n] > 0
