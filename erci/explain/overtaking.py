"""The paper's RQ1 overtaking study, rebuilt in highway-env (the paper used CARLA).

An ego vehicle drives behind a slower vehicle on a two-lane road; a faster vehicle may
come from behind in the left lane. A scripted controller with randomised timing,
aggressiveness and lane-change decisions produces continuous (acceleration, steering)
actions through highway-env's ``ContinuousAction``: some instances overtake cleanly,
some abort and fall back behind the slow vehicle, some collide. The outcome follows the
paper's Eq. 8 in spirit: ``2 * progress + collision`` with progress the fraction of the way
to a destination 300 m ahead and collision = -1 on a crash (0 otherwise).

The instances then go through the project's own causal module (TSCFs, GFCI PAG, resolved
DAG, strengths): ``make figure4`` / ``python -m erci.explain.figure4`` draw the results.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from erci.config import CausalConfig

EGO_LANE_Y, LEFT_LANE_Y = 4.0, 0.0
DT = 0.2  # policy frequency 5 Hz
DURATION_S = 14
DESTINATION_M = 300.0
STEER_RANGE = math.pi / 4
ACC_RANGE = 5.0


@dataclass
class Instance:
    actions: np.ndarray      # (T, 2): normalised acceleration, steering in [-1, 1]
    positions: np.ndarray    # (T + 1, 2): ego x, y
    phases: list[str]        # the controller's phase at each step
    outcome: float
    kind: str                # "overtake", "abort" or "collision"
    params: dict[str, float]


def _make_env():
    import gymnasium as gym
    import highway_env  # noqa: F401

    from erci.envs.highway import obs as highway_obs
    from erci.envs.highway import road as highway_road

    env = gym.make("highway-v0", config={
        "lanes_count": 2, "vehicles_count": 0, "duration": DURATION_S, "policy_frequency": int(1 / DT),
        "simulation_frequency": 10, "initial_lane_id": 1, "ego_spacing": 1, "offroad_terminal": False,
        "action": {"type": "ContinuousAction", "longitudinal": True, "lateral": True,
                   "acceleration_range": [-ACC_RANGE, ACC_RANGE], "steering_range": [-STEER_RANGE, STEER_RANGE]},
    })
    # the exact speed-ups of the training environments (the library's numbers bit for bit):
    # the library's pandas observation was 90 % of an instance's time, and nothing here reads it
    highway_obs.install(env)
    highway_road.install(env)
    return env


def _steer(y: float, heading: float, y_target: float, gain: float) -> float:
    """Normalised steering that drives the lateral position to ``y_target``."""
    angle = gain * 0.08 * (y_target - y) - 1.2 * heading
    return float(np.clip(angle / STEER_RANGE, -1.0, 1.0))


def run_instance(env, rng: np.random.Generator, seed: int) -> Instance:
    from highway_env.vehicle.behavior import IDMVehicle

    env.reset(seed=seed)
    u = env.unwrapped
    ego = u.vehicle
    ego.speed = float(rng.uniform(21, 25))
    x0 = float(ego.position[0])
    lane_r = u.road.network.get_lane(("0", "1", 1))
    lane_l = u.road.network.get_lane(("0", "1", 0))
    slow_speed = float(rng.uniform(14, 18))
    slow = IDMVehicle(u.road, lane_r.position(x0 + rng.uniform(28, 42), 0), heading=0.0, speed=slow_speed,
                      target_speed=slow_speed)
    slow.enable_lane_change = False
    u.road.vehicles.append(slow)
    params = {"prep_s": float(rng.uniform(0.6, 4.0)), "aggressiveness": float(rng.uniform(0.4, 1.0)),
              "abort": float(rng.random() < 0.3), "abort_after_s": float(rng.uniform(0.4, 1.6)),
              "left_traffic": float(rng.random() < 0.55), "left_gap_m": float(rng.uniform(5, 70))}
    if params["left_traffic"]:
        fast = IDMVehicle(u.road, lane_l.position(x0 - params["left_gap_m"], 0), heading=0.0,
                          speed=float(rng.uniform(29, 33)), target_speed=33.0)
        fast.enable_lane_change = False
        u.road.vehicles.append(fast)
    agg = params["aggressiveness"]
    phase, t_phase = "prepare", 0.0
    actions, positions, phases = [], [ego.position.copy()], []
    passed = False
    steps = int(DURATION_S / DT)
    for _ in range(steps):
        x, y, h = float(ego.position[0]), float(ego.position[1]), float(ego.heading)
        gap = float(slow.position[0] - x)
        if phase == "prepare":
            acc = 0.3 * (slow.speed - ego.speed) + 0.15 * (gap - 18.0)
            steer = _steer(y, h, EGO_LANE_Y, 1.0)
            if t_phase >= params["prep_s"]:
                phase, t_phase = "change_left", 0.0
        elif phase == "change_left":
            acc = 2.5 * agg
            steer = _steer(y, h, LEFT_LANE_Y, 1.0 + 2.0 * agg)
            if params["abort"] and t_phase >= params["abort_after_s"]:
                phase, t_phase = "abort", 0.0
            elif abs(y - LEFT_LANE_Y) < 0.6:
                phase, t_phase = "pass", 0.0
        elif phase == "pass":
            acc = 4.0 * agg
            steer = _steer(y, h, LEFT_LANE_Y, 1.0)
            if x > slow.position[0] + 12.0:
                passed = True
                phase, t_phase = "return_right", 0.0
        elif phase == "return_right":
            acc = 0.5
            steer = _steer(y, h, EGO_LANE_Y, 1.0 + agg)
            if abs(y - EGO_LANE_Y) < 0.3:
                phase, t_phase = "cruise", 0.0
        elif phase == "abort":
            acc = -3.0 * agg
            steer = _steer(y, h, EGO_LANE_Y, 1.0 + 2.0 * agg)
            if abs(y - EGO_LANE_Y) < 0.3:
                phase, t_phase = "follow", 0.0
        else:  # cruise or follow
            acc = 0.3 * (slow.speed - ego.speed) + 0.15 * (gap - 18.0) if phase == "follow" else 0.0
            steer = _steer(y, h, EGO_LANE_Y, 1.0)
        a = np.array([np.clip(acc / ACC_RANGE, -1, 1), steer], dtype=np.float32)
        _, _, terminated, truncated, _ = env.step(a)
        actions.append(a)
        positions.append(ego.position.copy())
        phases.append(phase)
        t_phase += DT
        if terminated or truncated:
            break
    crashed = bool(ego.crashed)
    progress = float(np.clip((ego.position[0] - x0) / DESTINATION_M, 0.0, 1.0))
    outcome = 2.0 * progress - (1.0 if crashed else 0.0)
    kind = "collision" if crashed else ("overtake" if passed else "abort")
    pos = np.array(positions)
    pos[:, 0] -= x0
    return Instance(np.array(actions), pos, phases, outcome, kind, params)


def generate(n: int = 300, seed: int = 0) -> list[Instance]:
    """``n`` seeded overtaking instances."""
    env = _make_env()
    rng = np.random.default_rng(seed)
    try:
        return [run_instance(env, rng, seed * 100_000 + i) for i in range(n)]
    finally:
        env.close()


# The study's settings where they differ from the causal module's defaults (erci.config.
# CausalConfig, the one source of the rest): a higher TICC switching cost and 4 TSCFs for
# 4-phase manoeuvres, a larger DTW fit sample, and dtw_impl "tslearn": the committed Figure 4
# files were made with tslearn's estimator (the compiled kernels compute the same algorithm
# but seed it from another generator).
STUDY_OVERRIDES = {"ticc_switch_cost": 8.0, "n_tscf": 4, "dtw_max_fit": 300, "dtw_impl": "tslearn"}


def study_config(params: dict | None = None) -> CausalConfig:
    """The causal module's config for the overtaking study (``params`` override it)."""
    return dataclasses.replace(CausalConfig(), **{**STUDY_OVERRIDES, **(params or {})})


def analyse(instances: list[Instance], params: dict | None = None, seed: int = 0):
    """The project's causal module on the instances (TSCFs, PAG, DAG, strengths)."""
    from erci.causal.pipeline import Episode, analyse_episodes

    episodes, slot = [], 0
    for inst in instances:
        episodes.append(Episode(inst.actions, inst.outcome, np.arange(slot, slot + len(inst.actions))))
        slot += len(inst.actions)
    return analyse_episodes(episodes, study_config(params), np.random.default_rng(seed))
