"""Fixtures of the Python module's tests: the m2as command of this build, and one small M²VAE and one short trained
run made with it once per session (tens of seconds), in M2AS_TEST_TMP (CTest sets it; else a temporary folder)."""
import os
import pathlib
import subprocess
import tempfile
import threading
import time

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
CLI = os.environ.get("M2AS_CLI", str(ROOT / "build" / "bin" / "m2as"))
# The config of every test here: the class-KL team of configs/class_kl.yaml (I = 4, robots deciding at once).
CONFIG = str(ROOT / "configs" / "class_kl.yaml")


def run_cli(*args, cwd=ROOT):
    """Runs the m2as command; its output on failure."""
    done = subprocess.run([CLI, *map(str, args)], cwd=cwd, capture_output=True, text=True)
    assert done.returncode == 0, f"m2as {' '.join(map(str, args))} failed:\n{done.stdout}\n{done.stderr}"
    return done


@pytest.fixture(scope="session")
def tmp_root():
    base = os.environ.get("M2AS_TEST_TMP")
    if base:
        os.makedirs(base, exist_ok=True)
        return pathlib.Path(tempfile.mkdtemp(prefix="session-", dir=base))
    return pathlib.Path(tempfile.mkdtemp(prefix="m2as-python-"))


@pytest.fixture(scope="session")
def vae(tmp_root):
    """An M²VAE pretrained for 12 epochs on 6000 readings of the default world (seed 1): the quick start's scale."""
    data, out = tmp_root / "data", tmp_root / "vae"
    run_cli("generate-data", "--config", "configs/env.yaml", "--samples", 6000, "--out", data)
    run_cli("pretrain", "--config", "configs/env.yaml", "--set", f"data.dir={data}", "--set", "train.epochs=12",
            "--seed", 1, "--out", out, "--force")
    return str(out / "checkpoint.pt")


@pytest.fixture(scope="session")
def trained(tmp_root, vae):
    """A class-KL team trained for 8 rounds (128 episodes) on that M²VAE: its run folder."""
    out = tmp_root / "rl"
    run_cli("train", "--config", CONFIG, "--vae", vae, "--set", "train.rounds=8", "--set", "train.eval_every=4",
            "--set", "train.eval_episodes=8", "--out", out, "--force")
    return out


def thread_share_during(call):
    """How much of its solo rate a spinning Python thread keeps while `call()` runs in this thread: about 1 when `call`
    releases the GIL, at most one switch interval (5 ms) of the call's time when it holds it. (share, call's seconds)."""
    count, stop = [0], threading.Event()

    def spin():
        while not stop.is_set():
            count[0] += 1

    t = threading.Thread(target=spin)
    t.start()
    try:
        c0, t0 = count[0], time.perf_counter()
        time.sleep(0.2)  # the spinner alone (sleeping releases the GIL)
        rate = (count[0] - c0) / (time.perf_counter() - t0)
        c1, t1 = count[0], time.perf_counter()
        call()
        during, seconds = count[0] - c1, time.perf_counter() - t1
    finally:
        stop.set()
        t.join()
    return during / (rate * seconds), seconds
