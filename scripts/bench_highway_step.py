"""Where a highway-env step spends its time, and what the exact speed-ups save.

For each environment (as the training loop builds it, erci.envs.make_env), random
actions from a fixed seed, episodes reset as they end: wall time per step split into the
simulation (highway-env's ``_simulate``: the other vehicles' IDM/MOBIL behaviour and
kinematics at the simulation frequency), the observation, the reward and the rest
(wrappers, info with its per-term rewards, termination; "reward" is ``_reward``), and the
time of a reset (Intersection simulates three seconds of traffic in it), once with the
library's own code and once with the exact speed-ups erci.envs.make_env installs
(erci/envs/highway/obs.py: the kinematics and occupancy-grid observations without pandas;
erci/envs/highway/road.py: the decision pass, neighbour searches, collision pairs and
right-of-way predictions computed once; erci/envs/highway/network.py: closest-lane searches
over the lanes that can be the closest), the same numbers bit for bit
(tests/test_highway_speedups.py). Runs alternate, medians over the repetitions, ratio in
the same invocation.

    .venv/bin/python scripts/bench_highway_step.py [--steps 300] [--reps 3] \
        [--envs highway-fast,intersection,highway,racetrack]
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

# name -> overrides of the study's configs (smoke profile: no episode cap of a profile)
ENVS = {
    "highway-fast": ["env=highway", "env.fast=true"],
    "highway": ["env=highway", "env.fast=false"],
    "intersection": ["env=intersection"],
    "racetrack": ["env=racetrack"],
}
PARTS = ("simulate", "observe", "reward")


def _cfg(overrides: list[str]):  # type: ignore[no-untyped-def]
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from erci.config import load_config

    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(Path(__file__).resolve().parents[1] / "conf"), version_base="1.3"):
        return load_config(compose(config_name="config", overrides=["profile=smoke", *overrides]))


def _timed(spent: dict[str, float], key: str, fn):  # type: ignore[no-untyped-def]
    def timed(*args, **kwargs):  # type: ignore[no-untyped-def]
        t = time.perf_counter()
        out = fn(*args, **kwargs)
        spent[key] += time.perf_counter() - t
        return out
    return timed


def profile_steps(overrides: list[str], speedups: bool, steps: int, seed: int) -> dict[str, float]:
    """ms per step: total and the parts of :data:`PARTS` (the rest is total minus them)."""
    from erci.envs import make_env

    env = make_env(_cfg(overrides).env, exact_speedups=speedups)
    u = env.unwrapped
    spent = dict.fromkeys(PARTS, 0.0)
    u._simulate = _timed(spent, "simulate", u._simulate)
    u._reward = _timed(spent, "reward", u._reward)
    define_spaces = u.define_spaces

    def define_spaces_timed() -> None:  # the observation object is rebuilt at every reset
        define_spaces()
        u.observation_type.observe = _timed(spent, "observe", u.observation_type.observe)

    u.define_spaces = define_spaces_timed
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    spent.update(dict.fromkeys(PARTS, 0.0))  # the first reset's observation is not a step's
    total, n, episodes, resets = 0.0, 0, 0, 0.0
    while n < steps:
        t = time.perf_counter()
        _, _, terminated, truncated, _ = env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))
        total += time.perf_counter() - t
        n += 1
        if terminated or truncated:
            episodes += 1
            before = dict(spent)  # reset's own observation and simulation are not a step's
            t = time.perf_counter()
            env.reset(seed=seed + episodes)
            resets += time.perf_counter() - t
            spent.update(before)
    env.close()
    out = {k: v / n * 1e3 for k, v in spent.items()}
    out["total"] = total / n * 1e3
    out["rest"] = out["total"] - sum(out[k] for k in PARTS)
    out["reset"] = resets / episodes * 1e3 if episodes else float("nan")
    out["with_resets"] = (total + resets) / n * 1e3  # what a training loop's step costs
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--envs", default="highway-fast,intersection,racetrack",
                    help=f"comma-separated, of {', '.join(ENVS)}")
    args = ap.parse_args()
    names = args.envs.split(",")
    for name in names:
        if name not in ENVS:
            raise SystemExit(f"error: --envs: unknown environment {name!r} (known: {', '.join(ENVS)})")
    for name in names:
        res: dict[bool, list[dict[str, float]]] = {False: [], True: []}
        for rep in range(args.reps):
            for sped in (False, True):
                res[sped].append(profile_steps(ENVS[name], sped, args.steps, seed=rep))
        print(f"\n{name} ({args.steps} steps, medians of {args.reps}), ms per step:")
        print(f"  {'':28s} {'library':>10s} {'exact speed-ups':>16s}")
        med = {a: {k: statistics.median(r[k] for r in res[a]) for k in res[a][0]} for a in res}
        for k in ("simulate", "observe", "reward", "rest", "total"):
            print(f"  {k:28s} {med[False][k]:10.2f} {med[True][k]:16.2f}")
        print(f"  {'reset (per episode)':28s} {med[False]['reset']:10.2f} {med[True]['reset']:16.2f}")
        print(f"  {'step with its share of resets':28s} {med[False]['with_resets']:10.2f} "
              f"{med[True]['with_resets']:16.2f}  ({med[False]['with_resets'] / med[True]['with_resets']:.2f}x)")
        paired = [s["total"] / f["total"] for s, f in zip(res[False], res[True], strict=True)]
        print(f"  step speed-up {med[False]['total'] / med[True]['total']:.2f}x "
              f"(per rep {', '.join(f'{r:.2f}' for r in paired)}); the simulation is "
              f"{100 * med[True]['simulate'] / med[True]['total']:.0f} % of a step with the speed-ups")


if __name__ == "__main__":
    main()
