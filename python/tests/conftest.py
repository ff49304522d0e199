"""A small scenario with every sensor, cheap enough for a test suite on two cores."""

import pathlib

import pytest

SMALL_SCENARIO = """
name = "python-small"
seed = 5

[world]
train_scenes = 2
val_unseen_scenes = 1

[rules]
max_steps = 6

[render]
rgb_resolution = 16
depth_resolution = 16

[audio.acoustics]
ray_count = 100
image_source_order = 1
max_duration_seconds = 0.3

[audio.listening]
response_block_points = 2

[audio.listening.spectrogram]
n_fft = 124
window_length = 120
hop_length = 256

[run]
episodes_per_task = 2

[bench]
parallel_episodes = 8
"""


@pytest.fixture(scope="session")
def scenario(tmp_path_factory) -> pathlib.Path:
    path = tmp_path_factory.mktemp("scenarios") / "small.toml"
    path.write_text(SMALL_SCENARIO)
    return path


@pytest.fixture(scope="session")
def scenario_without_sensors(tmp_path_factory) -> pathlib.Path:
    text = SMALL_SCENARIO.split("[render]")[0] + "[bench]\nparallel_episodes = 8\n"
    path = tmp_path_factory.mktemp("scenarios") / "no-sensors.toml"
    path.write_text(text)
    return path
