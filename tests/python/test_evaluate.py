"""m2as.evaluate: a Python policy evaluated on the same episodes as the registry's, into `m2as evaluate`'s files."""
import csv
import json

import pytest
import torch

import m2as
from conftest import CONFIG


def python_sweep(d):
    """The sweep baseline written in Python: candidate 1 (action 0, the nearest PoI not yet seen) while one is left."""
    nop = d["mask"].shape[1] - 1
    return torch.where(d["mask"][:, 0], 0, nop)


def test_a_python_policy_plays_the_episodes_of_the_registrys_and_writes_the_same_files(vae, tmp_path):
    out = tmp_path / "eval"
    result = m2as.evaluate(python_sweep, name="py_sweep", config=CONFIG, vae=vae, policies=["sweep"],
                           episodes=24, out=out, sets=["evaluate.num_envs=8"])
    assert set(result["policies"]) == {"sweep", "py_sweep"}
    assert result["paired"]["reference"] == "py_sweep"
    for metric, d in result["paired"]["policies"]["sweep"].items():
        assert d["mean"] == 0 and d["ci95"] == [0, 0], metric
    rows = list(csv.DictReader(open(out / "evaluation_episodes.csv")))
    mine = {r["seed"]: r for r in rows if r["policy"] == "py_sweep"}
    theirs = {r["seed"]: r for r in rows if r["policy"] == "sweep"}
    assert len(mine) == 24 and mine.keys() == theirs.keys()
    for seed, r in mine.items():
        assert {k: v for k, v in r.items() if k != "policy"} == {k: v for k, v in theirs[seed].items() if k != "policy"}
    saved = json.load(open(out / "evaluation.json"))
    assert saved["vae"]["path"] == vae and len(saved["vae"]["sha256"]) == 64 and "config" in saved
    assert saved["split"]["block"] == "validation"
    assert "py_sweep" in (out / "evaluation.md").read_text()
    assert result["table"].startswith("| policy |")


def test_evaluate_refuses_what_it_cannot_play(vae, tmp_path):
    with pytest.raises(m2as.Error, match="give a trained run's checkpoint, or a config and an M2VAE"):
        m2as.evaluate(python_sweep, out=tmp_path / "a")
    with pytest.raises(m2as.Error, match="'dqn' needs a trained run"):
        m2as.evaluate(python_sweep, config=CONFIG, vae=vae, policies=["dqn"], out=tmp_path / "b")
    with pytest.raises(m2as.Error, match="the policy 'sweep' is given twice"):
        m2as.evaluate(python_sweep, name="sweep", config=CONFIG, vae=vae, policies=["sweep"],
                      out=tmp_path / "c")
    with pytest.raises(m2as.Error, match=r"policy 'bad': action 7 of decision row 0 is not valid"):
        m2as.evaluate(lambda d: torch.full((d["mask"].shape[0],), 7), name="bad", config=CONFIG, vae=vae,
                      episodes=2, out=tmp_path / "d", sets=["evaluate.num_envs=2"])
    with pytest.raises(TypeError, match="callable"):
        m2as.evaluate(3, config=CONFIG, vae=vae, out=tmp_path / "e")
