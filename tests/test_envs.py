"""Every environment of the study builds, has the documented spaces, and runs an episode
through the real training loop."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from erci.envs import env_spec, make_env
from erci.train import train
from tests.conftest import compose_cfg, smoke_cfg

# name -> (resolved id under the smoke profile, action dim)
EXPECTED = {
    "pendulum": ("Pendulum-v1", 1),
    "reacher": ("Reacher-v5", 2),
    "humanoid": ("Humanoid-v5", 17),
    "highway": ("highway-fast-v0", 2),
    "intersection": ("erci/intersection-v2", 2),
    "racetrack": ("racetrack-v1", 1),
}


@pytest.mark.parametrize("name", list(EXPECTED))
def test_env_builds_with_flat_obs_and_unit_actions(name: str):
    cfg = compose_cfg(["profile=smoke", f"env={name}"])
    env = make_env(cfg.env)
    env_id, act_dim = EXPECTED[name]
    assert env.spec is not None and env.spec.id == env_id
    spec = env_spec(env, env_id)
    assert spec.act_dim == act_dim and spec.obs_dim > 0
    assert np.allclose(env.action_space.low, -1) and np.allclose(env.action_space.high, 1)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (spec.obs_dim,) and obs.dtype == np.float32
    env.close()


def test_array_observation_survives_a_deepcopy_of_the_environment():
    """highway-env deep-copies environments (its planners, simplify()): a copy's reset must
    rebuild the copy's own observation, array-based, and leave the original's alone."""
    import copy

    from erci.envs.highway.obs import ArrayKinematicObservation

    env = make_env(compose_cfg(["profile=smoke", "env=highway"]).env)
    env.reset(seed=0)
    original = env.unwrapped.observation_type
    twin = copy.deepcopy(env.unwrapped)
    twin.reset(seed=1)
    assert env.unwrapped.observation_type is original
    assert type(twin.observation_type) is ArrayKinematicObservation and twin.observation_type.env is twin
    env.close()


def test_highway_full_scale_id_is_highway_v0():
    cfg = compose_cfg(["profile=paper", "env=highway"])
    env = make_env(cfg.env)
    assert env.spec is not None and env.spec.id == "highway-v0"
    assert env.unwrapped.config["action"]["type"] == "ContinuousAction"
    env.close()


def test_deprecated_version_is_refused():
    cfg = compose_cfg(["profile=smoke", "env=intersection", "env.id=intersection-v1"])
    with pytest.raises(ValueError, match="out of date"):
        make_env(cfg.env)


@pytest.mark.parametrize("name", list(EXPECTED))
def test_one_episode_in_the_training_loop(name: str, tmp_path):
    # Long-lived tasks are capped so the test stays short; the loop is the real one.
    cfg = smoke_cfg(f"env={name}", "profile.episodes=1", "env.max_episode_steps=60", tmp=tmp_path)
    run_dir = train(cfg)
    with open(run_dir / "episodes.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 1
    assert 1 <= int(rows[0]["length"]) <= 60
    assert np.isfinite(float(rows[0]["return"]))


# ---------------------------------------------------------------- Intersection's arrival


@pytest.fixture(autouse=True)
def _library_traffic_restored():
    """Some tests here build highway-env's own Intersection, which sets attributes on the
    class of every environment's traffic: put them back after each test, so that later tests
    in this process (a pytest-xdist worker runs several files) drive the library's traffic."""
    from highway_env.vehicle.behavior import IDMVehicle

    names = ("DISTANCE_WANTED", "COMFORT_ACC_MAX", "COMFORT_ACC_MIN")
    saved = {n: getattr(IDMVehicle, n) for n in names}
    yield
    for n, v in saved.items():
        setattr(IDMVehicle, n, v)


def _intersection(env_id: str = "erci/intersection-v2"):
    return make_env(compose_cfg(["profile=smoke", "env=intersection", f"env.id={env_id}"]).env)


def _steer_full(env, steps: int = 3) -> list[tuple[tuple[str, str], float, bool]]:
    obs, _ = env.reset(seed=0)
    out = []
    for _ in range(steps):
        _, r, term, trunc, _ = env.step(np.array([0.0, -1.0], dtype=np.float32))
        out.append((env.unwrapped.vehicle.lane_index[:2], r, term))
        if term or trunc:
            break
    return out


def test_intersection_u_turn_is_not_an_arrival():
    # highway-env's own arrival test: full steering (-1) puts the ego on the exit lane of
    # its own road (il0 -> o0) and ends the episode as arrived after one step
    stock = _intersection("intersection-v2")
    lane, _, terminated = _steer_full(stock)[0]
    assert lane == ("il0", "o0") and terminated is True
    assert stock.unwrapped.has_arrived(stock.unwrapped.vehicle)
    stock.close()
    env = _intersection()
    steps = _steer_full(env)
    assert steps[0][0] == ("il0", "o0") and not any(term for _, _, term in steps)
    assert not env.unwrapped.has_arrived(env.unwrapped.vehicle)
    env.close()


def _place(env, lane: tuple[str, str], s: float) -> None:
    u = env.unwrapped
    v, ln = u.vehicle, u.road.network.get_lane((*lane, 0))
    v.position, v.heading = ln.position(s, 0.0), ln.heading_at(s)
    v.on_state_update()


def test_intersection_arrival_means_the_destination_exit():
    env = _intersection()
    env.reset(seed=0)
    u = env.unwrapped
    assert u.config["destination"] == "o1"
    for lane, s, want in [(("il1", "o1"), 30.0, True), (("il1", "o1"), 10.0, False), (("il0", "o0"), 30.0, False),
                          (("il2", "o2"), 30.0, False), (("il3", "o3"), 30.0, False)]:
        _place(env, lane, s)
        assert u.vehicle.lane_index[:2] == lane
        assert u.has_arrived(u.vehicle) is want, (lane, s)
    # reaching it ends the episode with the arrival reward
    u.road.vehicles = [u.vehicle]  # nothing to collide with
    _place(env, ("il1", "o1"), 30.0)
    _, r, term, trunc, _ = env.step(np.array([0.0, 0.0], dtype=np.float32))
    assert term and not trunc and r == u.config["arrived_reward"]
    env.close()


def test_intersection_observes_lane_offsets():
    env = _intersection()
    features = env.unwrapped.config["observation"]["features"]
    assert {"long_off", "lat_off", "ang_off"} <= set(features)
    assert env.observation_space.shape == (5 * len(features),)
    env.close()


def _trajectory(overrides: list[str], steps: int = 40, episodes: int = 1) -> list[bytes]:
    """Observations and rewards of seeded random-action episodes, as bytes."""
    env = make_env(compose_cfg(["profile=smoke", *overrides]).env)
    rng = np.random.default_rng(0)
    out = []
    for episode in range(episodes):
        obs, _ = env.reset(seed=5 + episode)
        out.append(obs.tobytes())
        for _ in range(steps):
            obs, reward, term, trunc, _ = env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))
            out += [obs.tobytes(), np.float64(reward).tobytes()]
            if term or trunc:
                break
    env.close()
    return out


def test_intersection_traffic_is_the_librarys(monkeypatch):
    """The private vehicle class changes nothing in Intersection itself: the same episodes
    with the library's own class (which the library then sets, restored afterwards) are
    the same bytes."""
    from highway_env.vehicle.behavior import IDMVehicle

    import erci.envs.intersection as intersection

    ours = _trajectory(["env=intersection"], steps=13, episodes=4)
    names = ("DISTANCE_WANTED", "COMFORT_ACC_MAX", "COMFORT_ACC_MIN")
    saved = {n: getattr(IDMVehicle, n) for n in names}
    monkeypatch.setattr(intersection, "private_vehicle_type", lambda path: path)
    try:
        library = _trajectory(["env=intersection"], steps=13, episodes=4)
        assert tuple(getattr(IDMVehicle, n) for n in names) == (7, 6, -3)  # the library set its own class
    finally:
        for n, v in saved.items():
            setattr(IDMVehicle, n, v)
    assert len(ours) > 20 and library == ours


def test_intersection_leaves_the_other_environments_traffic_alone():
    """highway-env's Intersection sets jam distance and comfort accelerations on the class
    of the other vehicles; a Highway or Racetrack env built later in the same process (a
    sweep worker running one cell after another) must still drive the library's traffic."""
    from highway_env.vehicle.behavior import IDMVehicle

    before = {e: _trajectory([f"env={e}"]) for e in ("highway", "racetrack")}
    attrs = (IDMVehicle.DISTANCE_WANTED, IDMVehicle.COMFORT_ACC_MAX, IDMVehicle.COMFORT_ACC_MIN)
    env = make_env(compose_cfg(["profile=smoke", "env=intersection"]).env)
    env.reset(seed=0)
    traffic = [v for v in env.unwrapped.road.vehicles if v is not env.unwrapped.vehicle]
    # Intersection's own traffic has the library's settings, on a class of its own
    assert traffic and all(isinstance(v, IDMVehicle) and type(v) is not IDMVehicle for v in traffic)
    settings = {(type(v).DISTANCE_WANTED, type(v).COMFORT_ACC_MAX, type(v).COMFORT_ACC_MIN) for v in traffic}
    assert settings == {(7, 6, -3)}
    env.close()
    assert attrs == (IDMVehicle.DISTANCE_WANTED, IDMVehicle.COMFORT_ACC_MAX, IDMVehicle.COMFORT_ACC_MIN)
    assert {e: _trajectory([f"env={e}"]) for e in ("highway", "racetrack")} == before


def test_intersection_needs_a_fixed_destination():
    cfg = compose_cfg(["profile=smoke", "env=intersection", "env.highway_config.destination=null"])
    with pytest.raises(ValueError, match="destination"):
        make_env(cfg.env)


@pytest.mark.slow
def test_intersection_random_episodes_arrive_only_at_the_destination():
    env = _intersection()
    rng = np.random.default_rng(0)
    ends = []
    for ep in range(30):
        env.reset(seed=ep)
        length, term, trunc = 0, False, False
        while not (term or trunc):
            _, _, term, trunc, _ = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
            length += 1
        v = env.unwrapped.vehicle
        ends.append((length, term, v.crashed, v.lane_index[:2]))
    env.close()
    arrivals = [e for e in ends if e[1] and not e[2]]
    assert all(lane == ("il1", "o1") for _, _, _, lane in arrivals)
    # the exit lane of o1 is a left turn through the intersection away: not within 3 steps
    assert all(t > 3 for t, *_ in arrivals)
    assert all(t == 13 for t, term, _, _ in ends if not term)  # the rest run out of time



def test_racetrack_paper_profile_has_no_episode_cap():
    # docs/protocol.md: the paper profile runs highway-env's whole 300 s task (1500 steps at
    # 5 Hz); only the quick profile caps it (100 steps)
    paper = compose_cfg(["profile=paper", "env=racetrack"])
    assert paper.env.max_episode_steps is None
    env = make_env(paper.env)
    u = env.unwrapped
    assert u.config["duration"] * u.config["policy_frequency"] == 1500
    assert env.spec is not None and env.spec.max_episode_steps is None
    env.close()
    assert compose_cfg(["profile=quick", "env=racetrack"]).env.max_episode_steps == 100


def test_racetrack_v0_is_accepted_as_the_paper_eras_id_and_drives_as_v1():
    """The one out-of-date id accepted on purpose (highway-env 1.8-1.10 ship only v0): with
    the same actions from the same seed it gives v1's observations and rewards bit for bit
    (docs/protocol.md, "Racetrack: v0 or v1"), exact speed-ups installed on both."""
    trajectories = []
    for env_id in ("racetrack-v0", "racetrack-v1"):
        cfg = compose_cfg(["profile=smoke", "env=racetrack", f"env.id={env_id}"])
        env = make_env(cfg.env)
        obs, _ = env.reset(seed=3)
        rng = np.random.default_rng(0)
        steps = [obs.tobytes()]
        for _ in range(40):
            obs, r, terminated, truncated, _ = env.step(rng.uniform(-0.2, 0.2, 1).astype(np.float32))
            steps.append(obs.tobytes() + np.float64(r).tobytes())
            if terminated or truncated:
                break
        env.close()
        trajectories.append(steps)
    assert len(trajectories[0]) > 5 and trajectories[0] == trajectories[1]
