"""The exact speed-ups of highway-env (erci/envs/highway/obs.py, erci/envs/highway/road.py,
erci/envs/highway/network.py) change no number.

Each environment of the study is built twice, with the speed-ups (``make_env``'s default)
and with the library's own code (``exact_speedups=False``), and driven by the same
actions: random ones, a fixed sinusoid, and a fixed linear feedback of the observation
(closed loop, so any difference in an observation would also change the actions). After
the reset and after every step, every vehicle's and object's state (position, heading,
speed, crash and hit flags, impact, lanes, targets, actions, timers, routes, yielding), the
environment's generator, the observation, reward, termination, truncation and info must
be equal bit for bit (floats compared by their bytes and type; the reset info's "action"
is an unseeded sample highway-env draws at every reset, so it and Racetrack's reward for
it are left out there). The default suite runs a
few short episodes per environment; ``-m slow`` runs many full ones.

Beside them, each speed-up is checked head-on against the library's function in the
situations where a bound or a tie decides: closest lanes at ties and lane ends, neighbours
at equal longitudinal coordinates, collision pairs at the bound, occupancy cells on cell
boundaries.
"""

from __future__ import annotations

import contextlib
import copy
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import pytest

from erci.envs import make_env
from tests.conftest import compose_cfg

ENVS = {
    "highway-v0": ["env=highway", "env.fast=false"],
    "highway-fast-v0": ["env=highway", "env.fast=true"],
    "erci/intersection-v2": ["env=intersection"],
    "racetrack-v1": ["env=racetrack"],
}
# Intersection with the observed vehicles in shuffled order (drawn from the environment's
# generator, by the array observation as by the library's)
SHUFFLED = ("erci/intersection-v2", ["+env.highway_config.observation.order=shuffled"])

# the vehicle attributes compared (those a vehicle class has)
FIELDS = ("position", "heading", "speed", "crashed", "hit", "impact", "lane_index", "target_lane_index",
          "target_speed", "speed_index", "action", "timer", "route", "lateral_speed", "yaw_rate",
          "is_yielding", "yield_timer", "DELTA", "check_collisions", "collidable", "solid")


def canon(x: Any) -> Any:
    """``x`` as nested tuples in which every number is its type and its bytes, so that
    equality means bit for bit equality (NaN equals NaN, -0.0 differs from 0.0)."""
    if isinstance(x, np.ndarray):
        return ("ndarray", x.dtype.str, x.shape, x.tobytes())
    if isinstance(x, (bool, np.bool_)):
        return (type(x).__name__, bool(x))
    if isinstance(x, (float, np.floating)):
        return (type(x).__name__, np.asarray(x).tobytes())
    if isinstance(x, (int, np.integer)):
        return (type(x).__name__, int(x))
    if x is None or isinstance(x, str):
        return x
    if isinstance(x, dict):
        return ("dict", tuple((k, canon(v)) for k, v in x.items()))
    if isinstance(x, (list, tuple)):
        return (type(x).__name__, tuple(canon(v) for v in x))
    raise TypeError(f"cannot compare a {type(x).__name__}")


def scene(env: Any) -> Any:
    """Every road entity's state and the environment's generator state."""
    u = env.unwrapped
    entities = [(type(v).__name__, tuple((f, canon(getattr(v, f))) for f in FIELDS if hasattr(v, f)))
                for v in u.road.vehicles + u.road.objects]
    return canon(u.np_random.bit_generator.state), entities


Policy = Callable[[int, np.ndarray], np.ndarray]


def policies(act_dim: int, obs_dim: int, seed: int) -> dict[str, Policy]:
    """Random actions, a fixed sinusoid, a fixed linear feedback and "ram" (full throttle
    straight ahead, into the traffic in front: the ego crashes within ~10 steps on the
    highways and at the intersection), all in [-1, 1]."""
    rng = np.random.default_rng(seed)
    w = np.random.default_rng(1234).normal(0.0, 0.5, (act_dim, obs_dim)) / np.sqrt(obs_dim)
    phase = np.arange(act_dim) * 1.3
    return {
        "random": lambda t, obs: rng.uniform(-1, 1, act_dim).astype(np.float32),
        "sinusoid": lambda t, obs: (0.6 * np.sin(0.7 * t + phase)).astype(np.float32),
        "linear": lambda t, obs: np.tanh(w @ obs.astype(np.float64)).astype(np.float32),
        "ram": lambda t, obs: np.eye(1, act_dim, dtype=np.float32)[0],
    }


def _without_sampled_action(info: dict[str, Any]) -> dict[str, Any]:
    """A reset's info without what highway-env computes from its unseeded action sample:
    the action and (Racetrack) the action's norm among the rewards."""
    assert "action" in info
    out = {k: v for k, v in info.items() if k != "action"}
    if "rewards" in out:
        out["rewards"] = {k: v for k, v in out["rewards"].items() if k != "action_reward"}
    return out


def run_both(env_id: str, episodes: dict[str, int], cap: int | None, seed: int = 0,
             extra: tuple[str, ...] = ()) -> dict[str, int]:
    """Step the environment with and without the speed-ups, ``episodes[policy]`` episodes
    per policy (at most ``cap`` steps each), asserting everything equal; returns counts of
    what happened, to check that the run exercised the sped-up code."""
    from highway_env.envs.common.observation import KinematicObservation, OccupancyGridObservation

    from erci.envs.highway.network import FastNetwork
    from erci.envs.highway.obs import ArrayKinematicObservation, ArrayOccupancyGridObservation
    from erci.envs.highway.road import memo_class

    overrides = ["profile=smoke", *ENVS[env_id], *extra] + ([f"env.max_episode_steps={cap}"] if cap else [])
    cfg = compose_cfg(overrides).env
    fast, stock = make_env(cfg), make_env(cfg, exact_speedups=False)
    assert fast.spec is not None and fast.spec.id == env_id
    counts = {"steps": 0, "episodes": 0, "crashes": 0, "lane_changes": 0, "terminated": 0}
    obs_dim = int(np.prod(fast.observation_space.shape))
    drive = policies(int(np.prod(fast.action_space.shape)), obs_dim, seed)
    for name, n in episodes.items():
        for ep in range(n):
            # each policy its own scenes; "ram" meets those of the random episodes
            reset_seed = 1000 * seed + {"sinusoid": 100, "linear": 200}.get(name, 0) + ep
            a, ia = fast.reset(seed=reset_seed)
            b, ib = stock.reset(seed=reset_seed)
            fu, su = fast.unwrapped, stock.unwrapped
            assert type(fu.road) is memo_class(type(su.road)) and type(fu.road) is not type(su.road)
            assert type(fu.road.network) is FastNetwork
            want = {KinematicObservation: ArrayKinematicObservation,
                    OccupancyGridObservation: ArrayOccupancyGridObservation}[type(su.observation_type)]
            assert type(fu.observation_type) is want
            # the reset info's "action" is a sample of the action space highway-env builds
            # afresh, unseeded, at every reset: not comparable between any two environments
            assert canon(_without_sampled_action(ia)) == canon(_without_sampled_action(ib))
            assert canon(a) == canon(b) and scene(fast) == scene(stock)
            t, done = 0, False
            while not done:
                action = drive[name](t, a)
                ra, rb = fast.step(action), stock.step(action)
                assert canon(ra) == canon(rb), (name, ep, t)
                assert scene(fast) == scene(stock), (name, ep, t)
                a, done, t = ra[0], bool(ra[2] or ra[3]), t + 1
                counts["steps"] += 1
                counts["crashes"] += sum(bool(v.crashed) for v in su.road.vehicles)
                counts["lane_changes"] += sum(getattr(v, "target_lane_index", v.lane_index) != v.lane_index
                                              for v in su.road.vehicles)
            counts["terminated"] += bool(ra[2])
            counts["episodes"] += 1
    fast.close()
    stock.close()
    return counts


@pytest.mark.parametrize(("env_id", "episodes", "cap"), [
    ("highway-v0", {"random": 1, "sinusoid": 1, "linear": 1}, 3),
    ("highway-fast-v0", {"random": 2, "sinusoid": 1, "linear": 1, "ram": 1}, 12),
    ("erci/intersection-v2", {"random": 1, "sinusoid": 1, "linear": 1, "ram": 1}, 8),
    ("racetrack-v1", {"random": 3, "sinusoid": 1, "linear": 1}, 20),
])
def test_speedups_are_the_librarys_bit_for_bit(env_id: str, episodes: dict[str, int], cap: int):
    counts = run_both(env_id, episodes, cap)
    assert counts["episodes"] == sum(episodes.values()) and counts["steps"] >= counts["episodes"]
    if env_id != "racetrack-v1":  # traffic that changes lanes or turns
        assert counts["lane_changes"] > 0
    if "ram" in episodes:  # a collision, and the episode's end on it
        assert counts["crashes"] > 0 and counts["terminated"] > 0


def test_shuffled_observation_order_is_the_librarys():
    env_id, extra = SHUFFLED
    counts = run_both(env_id, {"random": 1, "linear": 1}, 6, extra=tuple(extra))
    assert counts["episodes"] == 2


@pytest.mark.slow
@pytest.mark.parametrize(("env_id", "episodes", "cap"), [
    ("highway-v0", {"random": 4, "sinusoid": 3, "linear": 3, "ram": 2}, None),
    ("highway-fast-v0", {"random": 25, "sinusoid": 10, "linear": 10, "ram": 5}, None),
    ("erci/intersection-v2", {"random": 25, "sinusoid": 10, "linear": 10, "ram": 5}, None),
    ("racetrack-v1", {"random": 40, "sinusoid": 10, "linear": 10}, 300),
])
def test_speedups_are_the_librarys_over_many_episodes(env_id: str, episodes: dict[str, int], cap: int | None):
    counts = run_both(env_id, episodes, cap, seed=1)
    assert counts["episodes"] == sum(episodes.values())
    assert counts["terminated"] > 0  # crashes (or arrivals, or leaving the track) happened
    if env_id != "racetrack-v1":
        assert counts["crashes"] > 0 and counts["lane_changes"] > 0


# ---------------------------------------------------------------- each speed-up head-on


def _env(env_id: str, seed: int = 0) -> Any:
    env = make_env(compose_cfg(["profile=smoke", *ENVS[env_id]]).env)
    env.reset(seed=seed)
    return env


def _points(network: Any, rng: np.random.Generator, n: int) -> Iterator[tuple[np.ndarray, float | None]]:
    """Positions and headings where the closest lane is decided by a hair or a tie: on
    lane centres, exactly between lanes, at lane ends, beside them, and random ones."""
    lanes = network.lanes_list()
    box = np.array([lane.position(s, 0) for lane in lanes for s in (0.0, lane.length)])
    lo, hi = box.min(axis=0) - 20, box.max(axis=0) + 20
    for _ in range(n):
        lane, other = lanes[rng.integers(len(lanes))], lanes[rng.integers(len(lanes))]
        s = float(rng.choice([0.0, lane.length, rng.uniform(-10, lane.length + 10)]))
        kind = rng.integers(5)
        if kind == 0:
            p = lane.position(s, 0)
        elif kind == 1:  # half-way between two lanes' points: equal lateral distances
            p = (lane.position(s, 0) + other.position(float(rng.uniform(0, other.length)), 0)) / 2
        elif kind == 2:
            p = lane.position(s, float(rng.choice([-2.0, 2.0, rng.uniform(-6, 6)])))
        else:
            p = rng.uniform(lo, hi)
        heading = rng.choice([None, lane.heading_at(s), float(rng.uniform(-np.pi, np.pi)), 0.0, np.pi / 2])
        yield np.asarray(p, dtype=np.float64), heading


@pytest.mark.parametrize("env_id", ["highway-v0", "erci/intersection-v2", "racetrack-v1"])
def test_closest_lane_is_the_librarys(env_id: str):
    from highway_env.road.road import RoadNetwork

    from erci.envs.highway.network import FastNetwork

    env = _env(env_id)
    network = env.unwrapped.road.network
    assert type(network) is FastNetwork
    ties = 0
    for p, heading in _points(network, np.random.default_rng(0), 3000):
        want = RoadNetwork.get_closest_lane_index(network, p, heading)
        assert network.get_closest_lane_index(p, heading) == want, (p, heading)
        d = sorted(lane.distance_with_heading(p, heading) for lane in network.lanes_list())
        ties += d[0] == d[1]
    assert ties > 0  # the tie-breaking (the first lane of least distance) was exercised
    env.close()


@contextlib.contextmanager
def _in_pass(road: Any) -> Iterator[None]:
    """The road as inside a decision pass (its lane tables built on demand)."""
    from erci.envs.highway.road import _Pass

    road._pass = _Pass(road, road.network.lanes_list())
    try:
        yield
    finally:
        road._pass = None


@pytest.mark.parametrize("env_id", ["highway-fast-v0", "erci/intersection-v2"])
def test_neighbours_are_the_librarys_with_ties(env_id: str):
    """Within a decision pass, the neighbours of every vehicle on every lane (its own or
    not) are the library's, also where several vehicles share a longitudinal coordinate
    (copies placed at one vehicle's position and beside it)."""
    from highway_env.road.road import Road

    env = _env(env_id)
    u = env.unwrapped
    rng = np.random.default_rng(0)
    for _ in range(3):
        env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))
    road = u.road
    for v in list(road.vehicles[1:6]):  # twins: the same coordinate on the lane
        twin = copy.copy(v)
        twin.position = v.position.copy()
        road.vehicles.insert(int(rng.integers(len(road.vehicles) + 1)), twin)
    lane_indexes = list(road.network.lanes_dict())
    checked = 0
    with _in_pass(road):
        for v in road.vehicles:
            for index in [None, *lane_indexes]:
                got = road.neighbour_vehicles(v, index)
                want = Road.neighbour_vehicles(road, v, index)
                assert got[0] is want[0] and got[1] is want[1], (v, index)
                checked += want != (None, None)
    assert checked > 50
    env.close()


def _library_collisions(road: Any, dt: float) -> None:
    """``Road.step``'s collision loop, as the library writes it (without the motion)."""
    for i, vehicle in enumerate(road.vehicles):
        for other in road.vehicles[i + 1:]:
            vehicle.handle_collisions(other, dt)
        for other in road.objects:
            vehicle.handle_collisions(other, dt)


def test_collision_pairs_at_the_bound_are_the_librarys():
    """Chains of vehicles placed at, just inside and just outside the library's spherical
    pre-check distance, some driving at each other (they will intersect within the step
    though apart now), some overlapping several others, get the same crash flags and
    impacts (the last one set wins) from the pruned loop as from the library's."""
    from erci.envs.highway.road import FastRoad

    env = _env("highway-v0")
    road = env.unwrapped.road
    dt = 1 / env.unwrapped.config["simulation_frequency"]
    rng = np.random.default_rng(0)
    outcomes = set()
    for trial in range(60):
        vs = road.vehicles[:12]
        for k in range(1, len(vs)):  # each vehicle near the previous one
            a, b = vs[k - 1], vs[k]
            a.speed, b.speed = float(rng.uniform(0, 30)), float(rng.uniform(0, 30))
            reach = (a.diagonal + b.diagonal) / 2 + a.speed * dt
            gap = reach * float(rng.choice([1 - 1e-12, 1.0, 1 + 1e-12, 0.5, 0.8, 0.95, 1.3, 1 + 1e-7]))
            angle = float(rng.uniform(-np.pi, np.pi)) if trial % 2 else 0.0
            b.position = a.position + gap * np.array([np.cos(angle), np.sin(angle)])
            if rng.uniform() < 0.5:  # head-on: closing in within the step
                a.heading, b.heading = angle, angle + np.pi
            else:
                b.heading = float(rng.choice([0.0, rng.uniform(-1, 1)]))
        for v in road.vehicles:
            v.crashed, v.impact = False, None
        pruned, library = copy.deepcopy(road), copy.deepcopy(road)
        assert type(pruned) is FastRoad
        pruned._handle_collisions(dt)
        _library_collisions(library, dt)
        for x, y in zip(pruned.vehicles, library.vehicles, strict=True):
            assert x.crashed == y.crashed and canon(x.impact) == canon(y.impact), trial
            outcomes.add((bool(y.crashed), y.impact is not None))
    # overlaps, impacts without overlap (closing in) and misses all met
    assert {(True, True), (False, True), (False, False)} <= outcomes
    env.close()


def test_occupancy_grid_is_the_librarys_on_cell_boundaries():
    """Racetrack's grid from the array observation equals the library's, for observers on
    lane centres with axis-aligned headings (where waypoints fall on cell boundaries) and
    at random poses."""
    from highway_env.envs.common.observation import OccupancyGridObservation

    from erci.envs.highway.obs import ArrayOccupancyGridObservation

    env = _env("racetrack-v1")
    u = env.unwrapped
    obs = u.observation_type
    assert type(obs) is ArrayOccupancyGridObservation
    rng = np.random.default_rng(0)
    lanes = u.road.network.lanes_list()
    ego = u.vehicle
    differs_from_empty = 0
    for k in range(60):
        lane = lanes[rng.integers(len(lanes))]
        s = float(rng.uniform(0, lane.length))
        ego.position = lane.position(s, float(rng.choice([0.0, 0.0, rng.uniform(-3, 3)])))
        ego.heading = float(rng.choice([0.0, np.pi / 2, -np.pi, lane.heading_at(s), rng.uniform(-4, 4)]))
        if k % 3 == 0:
            ego.position = np.round(ego.position)  # on the grid of 3 m cells' multiples, nearly
        got = obs.observe()
        obs.__class__ = OccupancyGridObservation
        try:
            want = obs.observe()
        finally:
            obs.__class__ = ArrayOccupancyGridObservation
        assert canon(got) == canon(want), k
        differs_from_empty += bool(want.any())
    assert differs_from_empty > 30
    env.close()
