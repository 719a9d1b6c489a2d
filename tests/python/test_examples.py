"""The examples of examples/python, run as a user runs them: the DQN's short run beats `random` (a paired interval
above 0 on the same validation episodes), and the exported policy.pt decides as the C++ evaluation does."""
import json
import os
import subprocess
import sys

from conftest import CONFIG, ROOT


def run_example(name, *args):
    done = subprocess.run([sys.executable, str(ROOT / "examples" / "python" / name), *map(str, args)], cwd=ROOT,
                          capture_output=True, text=True, env=dict(os.environ))
    assert done.returncode == 0, f"{name} failed:\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}"
    return done.stdout


def test_the_python_dqn_learns_to_beat_random(vae, tmp_path):
    out = tmp_path / "dqn"
    stdout = run_example("dqn.py", "--config", CONFIG, "--vae", vae, "--rounds", 12, "--epsilon-steps", 3000,
                         "--eval-episodes", 60, "--baselines", "random", "--seed", 1, "--out", out)
    assert "round 12/12" in stdout and "episodes/s" in stdout
    evaluation = json.load(open(out / "eval" / "evaluation.json"))
    assert evaluation["paired"]["reference"] == "python_dqn"
    diff = evaluation["paired"]["policies"]["random"]["team_return"]
    assert diff["ci95"][0] > 0, f"python_dqn − random: {diff}"
    summary = json.load(open(out / "summary.json"))
    assert summary["episodes"] == 12 * 16 and summary["evaluation"]["python_dqn"] > summary["evaluation"]["random"]


def test_the_python_dqn_learns_with_robots_deciding_in_turn(vae, tmp_path):
    """configs/team.yaml: robots decide in turn, each state holding the claims of the robots before it."""
    out = tmp_path / "dqn_team"
    run_example("dqn.py", "--config", ROOT / "configs" / "team.yaml", "--vae", vae, "--rounds", 12,
                "--epsilon-steps", 3000, "--eval-episodes", 60, "--baselines", "random", "--seed", 1, "--out", out)
    evaluation = json.load(open(out / "eval" / "evaluation.json"))
    assert evaluation["decide_in_turn"] == ["camera", "lidar", "proximity"]
    diff = evaluation["paired"]["policies"]["random"]["team_return"]
    assert diff["ci95"][0] > 0, f"python_dqn − random: {diff}"


def test_the_exported_policy_decides_as_the_cpp_evaluation(trained, tmp_path):
    stdout = run_example("play_policy.py", "--run", trained, "--episodes", 30, "--out", tmp_path / "pp")
    assert "differ on 0 of 30 episodes" in stdout and "30 episodes, 0 differ" in stdout
