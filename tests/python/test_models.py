"""m2as.World, m2as.load_ros_map, m2as.M2VAE and m2as.policy: what the C++ objects hold, checked against the
environment that uses them and against the M²VAE's own definitions."""
import pathlib

import pytest
import torch

import m2as
from conftest import ROOT, thread_share_during

SPEC = [("camera", 96), ("lidar", 64), ("proximity", 64)]


def test_a_world_from_a_config_and_seed_holds_its_objects_and_robots_and_renders():
    world = m2as.World(ROOT / "configs" / "env.yaml", seed=3)
    assert world.num_objects == 8 and len(world.objects) == 8
    assert [r["modality"] for r in world.robots] == ["camera", "lidar", "proximity"]
    assert all(0 <= o["class_id"] < len(world.classes) for o in world.objects)
    assert world.objects[0]["class_name"] == world.classes[world.objects[0]["class_id"]]
    again = m2as.World(str(ROOT / "configs" / "env.yaml"), seed=3)
    assert again.objects == world.objects and m2as.World(ROOT / "configs" / "env.yaml", seed=4).objects != world.objects
    image = world.render(width=400)
    assert image.dtype == torch.uint8 and image.dim() == 3 and image.shape[2] == 3 and image.shape[1] >= 400
    cells = world.map.cells()
    assert cells.shape == (world.map.height, world.map.width) and set(cells.unique().tolist()) <= {0, 1, 2}
    with pytest.raises(m2as.Error, match="count"):
        m2as.World({"world": {"objects": {"count": 0}}})
    with pytest.raises(m2as.Error, match="nope"):
        m2as.World({"world": {"nope": 1}})


def test_a_ros_map_loads_and_a_world_is_placed_on_it():
    maps = sorted(pathlib.Path(ROOT / "maps").glob("*.yaml"))
    assert maps, "no ROS map in maps/"
    grid = m2as.load_ros_map(str(maps[0]))
    assert grid.width > 0 and grid.height > 0 and grid.resolution > 0 and str(maps[0].name) in grid.source
    world = m2as.World({"world": {"objects": {"count": 3}}}, seed=1, map=grid)
    assert world.map.width == grid.width and torch.equal(world.map.cells(), grid.cells())
    with pytest.raises(m2as.Error, match="missing.yaml"):
        m2as.load_ros_map(str(ROOT / "maps" / "missing.yaml"))


def test_the_m2vae_encodes_fuses_and_decodes_as_its_definitions_say(vae):
    model = m2as.M2VAE.load(vae)
    assert model.modalities == ["camera", "lidar", "proximity"] and model.sizes == [96, 64, 64]
    assert model.latent_dim == 2 and len(model.subsets) == 7
    torch.manual_seed(0)
    x = {name: torch.rand(5, size) for name, size in SPEC}
    mu, logvar = model.encode(x)
    assert mu.shape == (5, 2) and logvar.shape == (5, 2) and not mu.requires_grad
    # Fusion into a PoI nobody has seen is the single-modality encoder q(z | {m}) (docs/design.md#m2vae).
    mu_l, logvar_l = model.encode({"lidar": x["lidar"]})
    f_mu, f_logvar = model.fuse(torch.zeros(5, 2), torch.zeros(5, dtype=torch.long), "lidar", x["lidar"])
    assert torch.allclose(f_mu, mu_l, atol=1e-6) and torch.allclose(f_logvar, logvar_l, atol=1e-6)
    # Seen by the camera: the encoder of {camera, lidar} on (camera's decoding of mu, the lidar reading).
    x_hat = model.decode("camera", mu_l)
    assert x_hat.shape == (5, 96) and bool(((x_hat >= 0) & (x_hat <= 1)).all())
    f_mu, _ = model.fuse(mu_l, torch.full((5,), 1, dtype=torch.long), 1, x["lidar"])
    pair_mu, _ = model.encode({"camera": x_hat, "lidar": x["lidar"]})
    assert torch.allclose(f_mu, pair_mu, atol=1e-5)
    with pytest.raises(m2as.Error, match=r"lidar readings must be \[B, 64\]"):
        model.encode({"lidar": torch.rand(5, 63)})
    with pytest.raises(m2as.Error, match="no modality 'sonar'"):
        model.decode("sonar", mu)


def test_an_environment_fuses_with_its_m2vae():
    """The first observation of a PoI puts the single-modality encoder's mean of the reading into the state."""
    model = m2as.M2VAE(SPEC, seed=1)
    env = m2as.PerceivedEnv({}, model, num_envs=1)
    _, info0 = env.reset(seed=9)
    actions = torch.full((3,), env.num_actions - 1)
    actions[1] = 0  # only the lidar robot observes, its nearest candidate
    target = int(info0["candidate_object"][1, 0])
    _, _, _, _, info = env.step(actions)
    reading = info["readings"][1, :64]
    mu, _ = model.encode({"lidar": reading[None]})
    assert torch.allclose(env.mu(0)[target], mu[0], atol=1e-6)


def test_policies_by_name_decide_like_their_definitions():
    env = m2as.PerceivedEnv({}, m2as.M2VAE(SPEC), num_envs=2)
    obs, _ = env.reset(seed=5)
    nearest = m2as.policy("nearest", env)
    assert nearest.name == "nearest"
    assert torch.equal(nearest.act(), torch.where(obs["mask"][:, 0], 0, env.num_actions - 1))
    assert torch.equal(m2as.policy("stop", env).act(), torch.full((6,), env.num_actions - 1))
    actions = m2as.policy("random", env, seed=3).act()
    assert bool(obs["mask"].gather(1, actions[:, None]).all())
    with pytest.raises(m2as.Error, match="nearest, stop"):
        m2as.policy("nope", env)
    with pytest.raises(m2as.Error, match="dqn"):
        m2as.policy("dqn", env)


def test_an_untrained_m2vae_is_its_seeds_and_leaves_torchs_generator_alone():
    torch.manual_seed(123)
    expected = torch.rand(3)
    torch.manual_seed(123)
    a, b = m2as.M2VAE(SPEC, seed=5), m2as.M2VAE(SPEC, seed=5)
    assert torch.equal(torch.rand(3), expected)
    x = {"camera": torch.rand(2, 96)}
    assert torch.equal(a.encode(x)[0], b.encode(x)[0])
    assert not torch.equal(a.encode(x)[0], m2as.M2VAE(SPEC, seed=6).encode(x)[0])


def test_the_m2vae_releases_the_gil_while_it_encodes():
    """As for the environment (test_env.py): another Python thread keeps running during one long encode."""
    model = m2as.M2VAE(SPEC, seed=0)
    x = {"camera": torch.rand(100_000, 96)}
    share, seconds = thread_share_during(lambda: model.encode(x))
    assert seconds > 0.05 and share > 0.1, (share, seconds)
