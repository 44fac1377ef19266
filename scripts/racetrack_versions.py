"""racetrack-v0 against racetrack-v1 under the installed highway-env, side by side (issue 41).

highway-env 1.8-1.10, the versions of the paper's time, ship only ``racetrack-v0``; 1.12
adds ``racetrack-v1`` (connected-lane neighbours). This measures, for each id with the
project's Racetrack config (conf/env/racetrack.yaml: steering only), its observation and
action spaces, and the episodes of two fixed policies from the same reset seeds:
uniform random steering, and a hand-written lane keeper that steers toward the lane's
centre 5 m ahead. The library's own code runs here (erci.envs.make_env refuses the
out-of-date id v0), so the numbers are highway-env's.

    .venv/bin/python scripts/racetrack_versions.py [--random 30] [--keeper 5] [--cap 1500]
"""

from __future__ import annotations

import argparse
import math
import statistics
from pathlib import Path

import gymnasium as gym
import numpy as np
import yaml

IDS = ("racetrack-v0", "racetrack-v1")
CONFIG = Path(__file__).resolve().parents[1] / "conf" / "env" / "racetrack.yaml"


def make(env_id: str) -> gym.Env:
    import highway_env  # noqa: F401  (registers the ids)

    cfg = yaml.safe_load(CONFIG.read_text())["highway_config"]
    return gym.make(env_id, config=cfg)


def lane_keeper(env: gym.Env) -> np.ndarray:
    """Steer toward the centre of the current lane 5 m ahead."""
    base = env.unwrapped
    v = base.vehicle
    lane = base.road.network.get_lane(v.lane_index)
    s, lat = lane.local_coordinates(v.position)
    target = lane.heading_at(s + 5.0) - math.atan2(lat, 5.0)
    err = (target - v.heading + math.pi) % (2 * math.pi) - math.pi
    return np.array([np.clip(err / (math.pi / 4), -1.0, 1.0)], dtype=np.float32)


def episodes(env_id: str, policy: str, n: int, cap: int,
             trace: list[list[bytes]] | None = None) -> list[tuple[int, float, str]]:
    """(length, return, how it ended) of ``n`` episodes from reset seeds 0..n-1; ``trace``
    collects each episode's observations and rewards as bytes, to compare two ids."""
    env = make(env_id)
    rng = np.random.default_rng(0)
    out = []
    for seed in range(n):
        obs, _ = env.reset(seed=seed)
        steps_seen = [np.asarray(obs).tobytes()]
        ret, steps, end = 0.0, 0, "cap"
        while steps < cap:
            action = lane_keeper(env) if policy == "keeper" else rng.uniform(-1, 1, 1).astype(np.float32)
            obs, r, terminated, truncated, _ = env.step(action)
            steps_seen.append(np.asarray(obs).tobytes() + np.float64(r).tobytes())
            ret, steps = ret + float(r), steps + 1
            if terminated or truncated:
                crashed = env.unwrapped.vehicle.crashed
                on_road = env.unwrapped.vehicle.on_road
                end = "collision" if crashed else "off road" if not on_road else "time limit" if truncated else "end"
                break
        out.append((steps, ret, end))
        if trace is not None:
            trace.append(steps_seen)
    env.close()
    return out


def describe(rows: list[tuple[int, float, str]]) -> str:
    lengths = [r[0] for r in rows]
    returns = [r[1] for r in rows]
    ends = {e: sum(1 for r in rows if r[2] == e) for e in sorted({r[2] for r in rows})}
    return (f"length median {statistics.median(lengths):g}, mean {statistics.mean(lengths):.1f}, "
            f"range {min(lengths)}-{max(lengths)}; return mean {statistics.mean(returns):.1f}, "
            f"range {min(returns):.1f}-{max(returns):.1f}; ends {ends}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--random", type=int, default=30, help="episodes of uniform random steering per id")
    ap.add_argument("--keeper", type=int, default=5, help="episodes of the lane keeper per id")
    ap.add_argument("--cap", type=int, default=1500, help="steps at most per episode (the 300 s limit is 1500)")
    args = ap.parse_args(argv)
    traces: dict[tuple[str, str], list[list[bytes]]] = {}
    for env_id in IDS:
        env = make(env_id)
        print(f"{env_id}: {type(env.unwrapped).__name__}; observation {env.observation_space.shape}, "
              f"action {env.action_space}; duration {env.unwrapped.config['duration']} s at "
              f"{env.unwrapped.config['policy_frequency']} Hz", flush=True)
        env.close()
        for policy, n in (("random", args.random), ("keeper", args.keeper)):
            trace = traces.setdefault((env_id, policy), [])
            print(f"  {policy} ({n}): {describe(episodes(env_id, policy, n, args.cap, trace))}", flush=True)
    for policy in ("random", "keeper"):
        a, b = traces[(IDS[0], policy)], traces[(IDS[1], policy)]
        same = sum(x == y for x, y in zip(a, b, strict=True))
        steps = sum(len(x) for x in a)
        print(f"{policy}: {same} of {len(a)} episodes ({steps} observations) equal bit for bit "
              f"in {IDS[0]} and {IDS[1]}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
