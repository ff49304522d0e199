"""vxn.VectorEnv and vxn.Env against gymnasium's API, with the engine's own guarantees:
determinism, views that are not copies, same-step autoreset with final observations, and
clear exceptions for bad input."""

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

import vxn  # noqa: E402
from gymnasium.utils.env_checker import check_env  # noqa: E402

STOP = vxn.ACTION_COUNT - 1


def random_actions(env, rng, stop_share=0.0):
    actions = rng.integers(0, vxn.ACTION_COUNT - 1, size=env.num_envs)
    actions[rng.random(env.num_envs) < stop_share] = STOP
    return actions


def test_spaces_describe_every_observation(scenario):
    env = vxn.VectorEnv(scenario, seed=1)
    assert env.num_envs == 8
    assert env.single_action_space == gymnasium.spaces.Discrete(13)
    assert env.metadata["autoreset_mode"] == gymnasium.vector.AutoresetMode.SAME_STEP
    space = env.single_observation_space
    assert space["rgb"].shape == (12, 16, 16, 3) and space["rgb"].dtype == np.uint8
    assert space["depth"].shape == (12, 16, 16) and space["depth"].dtype == np.float32
    assert space["audio"].shape[0] == 12 and space["audio"].shape[-1] == 2
    assert space["goal_image"].shape == (16, 16, 3)
    assert space["goal_sound"].shape == space["audio"].shape
    assert space["instruction"].shape == (vxn.INSTRUCTION_TOKENS,)
    observations, infos = env.reset(seed=3)
    assert env.observation_space.contains(observations)
    rng = np.random.default_rng(0)
    for _ in range(8):
        observations, rewards, terminated, truncated, infos = env.step(random_actions(env, rng, 0.2))
        assert env.observation_space.contains(observations)
        for row in range(env.num_envs):
            single = {name: values[row] for name, values in observations.items()}
            assert space.contains(single)
        assert rewards.shape == (8,) and rewards.dtype == np.float64
        assert terminated.dtype == np.bool_ and truncated.dtype == np.bool_
        assert not np.any(terminated & truncated)
        for final in infos.get("final_obs", []):
            if final is not None:
                assert space.contains(final)
    # Every task's target is where the task says it is.
    tasks = observations["task"]
    image_goal = tasks == vxn.TASKS.index("image_goal")
    assert np.all(observations["goal_image"][~image_goal] == 0)
    vln = tasks == vxn.TASKS.index("vln")
    assert np.all(observations["instruction_length"][~vln] == 0)
    assert np.all(observations["instruction_length"][vln] > 0)
    no_category = vxn.OBJECT_CATEGORIES
    object_goal = tasks == vxn.TASKS.index("object_goal")
    assert np.all(observations["object_category"][~object_goal] == no_category)
    assert np.all(observations["object_category"][object_goal] < no_category)
    env.close()


def run(scenario, seed, steps):
    env = vxn.VectorEnv(scenario, seed=seed, copy=True)
    rng = np.random.default_rng(seed)
    trace = [env.reset(seed=seed)[0]]
    for _ in range(steps):
        observations, rewards, terminated, truncated, infos = env.step(random_actions(env, rng, 0.1))
        trace.append((observations, rewards, terminated, truncated, infos.get("final_info")))
    env.close()
    return trace


def assert_same(first, second):
    if isinstance(first, dict):
        assert first.keys() == second.keys()
        for key in first:
            assert_same(first[key], second[key])
    elif isinstance(first, (tuple, list)):
        assert len(first) == len(second)
        for a, b in zip(first, second):
            assert_same(a, b)
    elif first is None:
        assert second is None
    else:
        np.testing.assert_array_equal(first, second)


def test_the_same_seed_gives_identical_arrays(scenario):
    first = run(scenario, seed=7, steps=10)
    second = run(scenario, seed=7, steps=10)
    assert_same(first, second)
    other = run(scenario, seed=8, steps=2)
    assert not np.array_equal(first[0]["rgb"], other[0]["rgb"])


def test_reset_with_a_seed_repeats_the_episodes(scenario):
    env = vxn.VectorEnv(scenario, copy=True)
    first, _ = env.reset(seed=11)
    env.step(np.zeros(env.num_envs, dtype=np.int64))
    again, _ = env.reset(seed=11)
    assert_same(first, again)
    env.close()


def test_observations_are_read_only_views_overwritten_in_place(scenario):
    env = vxn.VectorEnv(scenario, seed=2)
    observations, _ = env.reset(seed=2)
    rgb = observations["rgb"]
    assert not rgb.flags.writeable and not rgb.flags.owndata
    with pytest.raises(ValueError):
        rgb[0, 0, 0, 0, 0] = 1
    kept = np.array(rgb)
    moved, *_ = env.step(np.zeros(env.num_envs, dtype=np.int64))
    # The old view shows the new observations: it is the engine's buffer, not a copy.
    np.testing.assert_array_equal(rgb, moved["rgb"])
    assert not np.array_equal(kept, rgb)
    env.close()
    # A view outlives close: its memory stays alive while it exists.
    assert rgb.sum() >= 0


def test_an_ended_episode_reports_its_final_observation_and_metrics(scenario):
    env = vxn.VectorEnv(scenario, seed=4)
    observations, _ = env.reset(seed=4)
    last = {name: np.array(values) for name, values in observations.items()}
    # STOP everywhere: every episode ends by STOP (terminated) without moving, so its final
    # observation is the one it stopped on.
    observations, rewards, terminated, truncated, infos = env.step(np.full(env.num_envs, STOP))
    assert terminated.all() and not truncated.any()
    assert infos["_final_obs"].all() and infos["_final_info"].all()
    for env_index in range(env.num_envs):
        final = infos["final_obs"][env_index]
        for name in final:
            np.testing.assert_array_equal(final[name], last[name][env_index], err_msg=name)
    final_info = infos["final_info"]
    for name in vxn.METRICS:
        assert final_info[name].shape == (env.num_envs,)
        assert final_info[f"_{name}"].all()
    assert np.all(final_info["steps"] == 1)
    vln = last["task"] == vxn.TASKS.index("vln")
    assert np.all(np.isfinite(final_info["ndtw"][vln]))
    assert np.all(np.isnan(final_info["ndtw"][~vln]))
    # Running out of steps (max_steps = 6) truncates; the final observation is where the
    # episode ended, not the new episode's first.
    for step in range(6):
        observations, rewards, terminated, truncated, infos = env.step(np.zeros(env.num_envs, dtype=np.int64))
    assert truncated.all() and not terminated.any()
    assert np.all(infos["final_info"]["steps"] == 6)
    differs = [
        not np.array_equal(infos["final_obs"][i]["rgb"], observations["rgb"][i])
        for i in range(env.num_envs)
    ]
    assert all(differs)
    # In a step where nothing ends there are no final observations.
    observations, rewards, terminated, truncated, infos = env.step(np.zeros(env.num_envs, dtype=np.int64))
    assert "final_obs" not in infos
    env.close()


def test_the_oracle_reaches_its_goals(scenario):
    env = vxn.VectorEnv(scenario, seed=6, oracle=True, overrides={"rules.max_steps": 200})
    env.reset(seed=6)
    successes = []
    for _ in range(200):
        observations, rewards, terminated, truncated, infos = env.step(env.oracle_actions())
        if "final_info" in infos:
            ended = infos["_final_info"]
            successes.extend(infos["final_info"]["success"][ended])
        if len(successes) >= env.num_envs:
            break
    assert len(successes) >= env.num_envs
    assert np.mean(successes) > 0.9
    env.close()


def test_an_evaluation_split_runs_each_episode_once(scenario):
    env = vxn.VectorEnv(scenario, split="val_unseen", num_envs=4, seed=1)
    _, infos = env.reset()
    assert infos["active"].all()
    ended = 0
    for _ in range(40):
        _, _, terminated, truncated, infos = env.step(np.zeros(4, dtype=np.int64))
        ended += int((terminated | truncated).sum())
        if not infos["active"].any():
            break
    # Two episodes per task (run.episodes_per_task), four tasks.
    assert ended == 8 and not infos["active"].any()
    env.close()


def test_a_scenario_without_sensors_observes_its_targets_only(scenario_without_sensors):
    env = vxn.VectorEnv(scenario_without_sensors, seed=1)
    observations, _ = env.reset()
    assert set(observations) == {"task", "object_category", "instruction", "instruction_length"}
    assert env.render() is None
    env.close()


def test_render_shows_a_panorama(scenario):
    env = vxn.VectorEnv(scenario, seed=1)
    env.reset()
    picture = env.render(3)
    assert picture.dtype == np.uint8 and picture.ndim == 3 and picture.shape[2] == 3
    assert picture.shape[1] == 12 * 16 and picture.shape[0] == 2 * 16
    with pytest.raises(ValueError, match="not below num_envs"):
        env.render(8)
    env.close()


@pytest.mark.parametrize(
    "overrides, match",
    [
        ({"render.rgb_resolution": 0}, "render.rgb_resolution"),
        ({"render.rgb_resolution": "big"}, "render.rgb_resolution"),
        ({"rules.steps_max": 3}, "rules.steps_max"),
        ({"seed.low": 1}, "not a table"),
        ({"rules.max_steps": object()}, "override rules.max_steps"),
        ({3: 1}, "override keys are dotted strings"),
    ],
)
def test_bad_overrides_raise_value_errors_naming_them(scenario, overrides, match):
    with pytest.raises(ValueError, match=match):
        vxn.VectorEnv(scenario, overrides=overrides)


def test_bad_arguments_raise_clear_errors(scenario, tmp_path):
    with pytest.raises(ValueError, match="cannot be read"):
        vxn.VectorEnv(tmp_path / "missing.toml")
    broken = tmp_path / "broken.toml"
    broken.write_text('name = "x"\n[rules\n')
    with pytest.raises(ValueError, match="broken.toml, line 2"):
        vxn.VectorEnv(broken)
    with pytest.raises(ValueError, match="split"):
        vxn.VectorEnv(scenario, split="test")
    with pytest.raises(ValueError, match="num_envs"):
        vxn.VectorEnv(scenario, num_envs=0)
    env = vxn.VectorEnv(scenario, seed=1)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(8, dtype=np.int64))
    env.reset()
    with pytest.raises(ValueError, match=r"shape \(8,\)"):
        env.step(np.zeros(7, dtype=np.int64))
    with pytest.raises(ValueError, match=r"shape \(8,\)"):
        env.step(np.zeros((8, 1), dtype=np.int64))
    with pytest.raises(ValueError, match=r"actions\[2\] is 13"):
        env.step(np.array([0, 0, 13, 0, 0, 0, 0, 0]))
    with pytest.raises(ValueError, match=r"actions\[0\] is -1"):
        env.step(np.array([-1, 0, 0, 0, 0, 0, 0, 0]))
    with pytest.raises(ValueError, match="integers"):
        env.step(np.full(8, 0.5))
    with pytest.raises(RuntimeError, match="oracle=True"):
        env.oracle_actions()
    env.close()
    assert env.closed
    for call in (
        lambda: env.reset(),
        lambda: env.step(np.zeros(8, dtype=np.int64)),
        lambda: env.render(),
        lambda: env.oracle_actions(),
    ):
        with pytest.raises(RuntimeError, match="closed"):
            call()


def test_the_single_env_passes_gymnasiums_checker(scenario):
    env = vxn.Env(scenario, seed=1)
    check_env(env, skip_render_check=False)
    observation, info = env.reset(seed=5)
    assert env.observation_space.contains(observation)
    observation, reward, terminated, truncated, info = env.step(STOP)
    assert terminated and not truncated
    assert set(vxn.METRICS) <= set(info)
    env.close()
