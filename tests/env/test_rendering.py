"""render_mode="rgb_array": a picture of the fin that video recorders can use, and render_mode
"rerun" saying where it writes."""

import gymnasium as gym
import numpy as np
import pytest

import fufgym  # noqa: F401


@pytest.fixture(scope="module")
def frames():
    env = gym.make("fufgym/FinCrawl-v0", render_mode="rgb_array")
    env.reset(seed=0, options={"friction": 0.6})
    first = env.render()
    for _ in range(8):
        env.step(env.unwrapped.action_mapping.nominal_action())
    later = env.render()
    env.close()
    return first, later


def test_rgb_array_is_a_picture_that_changes_with_the_state(frames):
    first, later = frames
    assert first.shape == (360, 640, 3) and first.dtype == np.uint8
    # Not a blank canvas: the ground, the fin and the text cover many colours...
    assert len(np.unique(first.reshape(-1, 3), axis=0)) > 50
    # ... and the fin has moved after 0.8 s of the gait (rays swung, contact colours).
    assert np.count_nonzero(np.any(first != later, axis=2)) > 0.01 * first.shape[0] * first.shape[1]


def test_render_before_reset_is_an_error():
    env = gym.make("fufgym/FinCrawl-v0", render_mode="rgb_array")
    with pytest.raises(gym.error.ResetNeeded):  # gymnasium's order enforcing
        env.render()
    with pytest.raises(RuntimeError, match="reset"):  # the env itself, unwrapped
        env.unwrapped.render()


def test_record_video_writes_an_episode(tmp_path):
    pytest.importorskip("moviepy")
    from gymnasium.wrappers import RecordVideo

    env = RecordVideo(gym.make("fufgym/FinCrawl-v0", render_mode="rgb_array", max_episode_steps=3), str(tmp_path), episode_trigger=lambda k: True, disable_logger=True)
    env.reset(seed=0)
    for _ in range(3):
        env.step(env.action_space.sample())
    env.close()
    videos = list(tmp_path.glob("*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 1000


def test_rerun_mode_says_where_it_writes(tmp_path, capsys):
    env = gym.make("fufgym/FinCrawl-v0", render_mode="rerun", recording={"folder": str(tmp_path)}, max_episode_steps=1)
    env.reset(seed=0)
    env.close()
    assert f"fufgym: recording episode 0 to {tmp_path / 'episode_0000.rrd'}" in capsys.readouterr().err


def test_sb3_vec_video_recorder_writes_a_video(tmp_path):
    """stable-baselines3's VecVideoRecorder over a DummyVecEnv of the rgb_array env: a video of
    the recorded steps."""
    pytest.importorskip("moviepy")
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.vec_env import DummyVecEnv, VecVideoRecorder

    venv = DummyVecEnv([lambda: gym.make("fufgym/FinCrawl-v0", render_mode="rgb_array", max_episode_steps=4)])
    venv = VecVideoRecorder(venv, str(tmp_path), record_video_trigger=lambda step: step == 0, video_length=3, name_prefix="fin")
    venv.reset()
    for _ in range(4):
        venv.step(np.zeros((1, venv.action_space.shape[0]), dtype=np.float32))
    venv.close()
    videos = list(tmp_path.glob("fin*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 1000


@pytest.mark.slow  # the water fin's formation: seconds on a loaded machine
def test_the_swim_env_renders_without_a_ground():
    env = gym.make("fufgym/FinSwim-v0", render_mode="rgb_array")
    env.reset(seed=0)
    first = env.render()
    env.step(env.unwrapped.action_mapping.nominal_action())
    second = env.render()
    env.close()
    assert first.shape == (360, 640, 3) and first.dtype == np.uint8
    assert np.any(first != second)  # the fin moved


def test_a_soft_section_is_drawn_in_the_soils_colour():
    """FinTerrain-v0 on two soft sections (meeting at x = 0.2 m): the picture shows the soil's colour
    (rendering.SOIL, to within the antialiasing's rounding of one level), the same course with
    a flat section instead does not."""
    from fufgym.rendering import SOIL

    target = np.round(255 * np.array(SOIL))
    counts = []
    for kind in ("soft", "friction"):
        course = {"course_start": -1.0, "course_length": 2.0, "section_length": [1.2, 1.2], "friction": [0.6, 0.6], "kinds": [kind], "relief_start": -1.0}
        env = gym.make("fufgym/FinTerrain-v0", fidelity="fast", render_mode="rgb_array", terrain=course)
        env.reset(seed=0)
        picture = env.render()
        env.close()
        counts.append(int(np.count_nonzero(np.all(np.abs(picture.astype(float) - target) <= 1.0, axis=2))))
    soft, flat = counts
    assert soft > 0.02 * 360 * 640 and flat == 0, counts
