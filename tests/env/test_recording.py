"""rerun recordings: one .rrd per episode, verified by `rerun rrd verify` and read back."""

from __future__ import annotations

import shutil
import subprocess
import sys
from collections import defaultdict

import gymnasium as gym
import numpy as np
import pytest

import fufgym  # noqa: F401

ENTITIES_PER_FRAME = ("/world/fin", "/world/rays", "/world/contact_forces", "/world/marker_M", "/world/marker_M_trail", "/plots/mu")
ENTITIES_PER_STEP = ("/plots/thrust", "/plots/power", "/plots/reward/thrust", "/plots/reward/energy", "/plots/reward/smoothness", "/plots/reward/total")


def read_back(path):
    import rerun.chunk as rc

    reader = rc.RrdReader(path)
    assert len(reader.recordings()) == 1 and len(reader.blueprints()) == 1
    times = defaultdict(set)
    static = set()
    for chunk in reader.stream():
        batch = chunk.to_record_batch()
        if chunk.is_static:
            static.add(chunk.entity_path)
        elif "physics_time" in batch.schema.names:
            times[chunk.entity_path] |= set(batch.column("physics_time").to_pylist())
    return times, static


def rerun_cli():
    exe = shutil.which("rerun")
    if exe is None:
        pytest.skip("the rerun CLI (rerun-sdk) is not on PATH")
    return exe


def test_render_mode_rerun_writes_one_verified_file_per_episode(tmp_path):
    steps = 3
    env = gym.make("fufgym/FinCrawl-v0", render_mode="rerun", recording={"folder": str(tmp_path)})
    a = env.unwrapped.action_mapping.nominal_action()
    for seed in (0, 1):
        env.reset(seed=seed, options={"friction": 0.6})
        for _ in range(steps if seed == 0 else 1):
            env.step(a)
    env.close()
    files = sorted(tmp_path.glob("*.rrd"))
    assert [f.name for f in files] == ["episode_0000.rrd", "episode_0001.rrd"]
    out = subprocess.run([rerun_cli(), "rrd", "verify", *map(str, files)], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr + out.stdout
    times, static = read_back(files[0])
    assert "/world/ground" in static
    grid = [0.1 * k for k in range(steps + 1)]
    for entity in ENTITIES_PER_FRAME:  # a frame at reset and one per step
        got = sorted(t.total_seconds() if hasattr(t, "total_seconds") else t / 1e9 for t in times[entity])
        assert np.allclose(got, grid, atol=1e-9), (entity, got)
    for entity in ENTITIES_PER_STEP:  # one value per step
        got = sorted(t.total_seconds() if hasattr(t, "total_seconds") else t / 1e9 for t in times[entity])
        assert np.allclose(got, grid[1:], atol=1e-9), (entity, got)


def test_wrapper_records_rail_env(tmp_path):
    from fufgym.recording import RecordEpisodes

    env = RecordEpisodes(gym.make("fufgym/FinCrawlRail-v0"), folder=tmp_path)
    env.reset(seed=0)
    env.step(env.action_space.sample())
    env.close()
    (path,) = tmp_path.glob("*.rrd")
    times, _ = read_back(path)
    assert len(times["/plots/speed"]) == 1 and len(times["/world/fin"]) == 2


@pytest.mark.slow
def test_recording_is_free_when_off():
    """Without render_mode the env never imports rerun."""
    code = (
        "import sys, gymnasium as gym, fufgym\n"
        "env = gym.make('fufgym/FinCrawl-v0'); env.reset(seed=0); env.step(env.action_space.sample())\n"
        "print('RERUN', 'rerun' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env={**__import__("os").environ, "NUMBA_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"})
    assert out.returncode == 0, out.stderr
    assert "RERUN False" in out.stdout


@pytest.mark.slow
def test_stream_reaches_a_running_rerun_process(tmp_path):
    """Streaming (stream="connect"): a headless rerun process (`rerun --test-receive`, the rerun CLI's
    ingestion check: it fails if nothing arrives) receives the episode and exits cleanly."""
    import re
    import socket
    import time

    from fufgym.recording import RecordEpisodes

    with socket.socket() as s:  # a free port
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    log = tmp_path / "receive.log"
    with open(log, "w") as out:
        proc = subprocess.Popen([rerun_cli(), "--test-receive", "--port", str(port)], stdout=out, stderr=subprocess.STDOUT, cwd=tmp_path)
    try:
        deadline = time.monotonic() + 30
        while "Listening for gRPC" not in log.read_text():
            assert proc.poll() is None and time.monotonic() < deadline, log.read_text()
            time.sleep(0.1)
        env = RecordEpisodes(gym.make("fufgym/FinCrawl-v0"), stream="connect", url=f"rerun+http://127.0.0.1:{port}/proxy")
        env.reset(seed=0, options={"friction": 0.6})
        a = env.unwrapped.action_mapping.nominal_action()
        for _ in range(3):
            env.step(a)
        env.close()
        code = proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    text = log.read_text()
    assert code == 0, text
    received = re.search(r"receiving (\d+) messages", text)
    # At least the static scene, the blueprint and one message per logged entity and step arrived.
    assert "Received first message" in text and (received is None or int(received.group(1)) >= 3 * len(ENTITIES_PER_STEP)), text
