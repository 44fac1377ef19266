"""Env steps per second during updates: our TD3 against stable-baselines3's TD3.

"ours" is the default fast path (stacked twin critics, fused Adam); "ours-textbook" the
straightforward update (algo.batched_critics=false algo.manual_backward=false algo.fused_adam=false), which computes
the same update. Same settings for all (Reacher-v5, 256-256 MLPs, batch 256, learning starts 1000, one
gradient step per env step, Gaussian action noise 0.1, lr 3e-4, same torch thread count),
run back to back in this process, alternating, several repetitions. Only the steps after
learning starts are timed. Prints each repetition, the medians and the ratio ours / SB3,
then where our training loop spends a step (action selection, env step, replay add, batch
draw, batch gather, the update, priority update, everything else; medians over the reps),
then a torch.profiler breakdown of one update (matmul kernels vs everything else) against
the compute limit.

    .venv/bin/python scripts/bench_throughput.py [--steps 3000] [--reps 3] [--threads 1]
    .venv/bin/python scripts/bench_throughput.py --loop-only [--reps 5]        # the loop breakdown
    .venv/bin/python scripts/bench_throughput.py --breakdown-only [--threads 2]   # profile of one update
    .venv/bin/python scripts/bench_throughput.py --backward-ab [--reps 9]      # autograd vs hand-derived backward
    .venv/bin/python scripts/bench_throughput.py --op-table [--reps 5]         # our update vs SB3's, op by op
    .venv/bin/python scripts/bench_throughput.py --gemm [--reps 7]             # stacked vs per-critic GEMMs
"""

from __future__ import annotations

import argparse
import contextlib
import statistics
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from erci.run.layout import EPISODES

LEARNING_STARTS = 1000


def ours(steps: int, threads: int, seed: int, extra: tuple[str, ...] = ()) -> float:
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from erci.config import load_config
    from erci.train import train

    episodes = steps // 50  # Reacher-v5 episodes are 50 steps
    GlobalHydra.instance().clear()
    with tempfile.TemporaryDirectory() as tmp, initialize_config_dir(
            config_dir=str(Path(__file__).resolve().parents[1] / "conf"), version_base="1.3"):
        cfg = load_config(compose(config_name="config", overrides=[
            "algo=td3", "buffer=uniform", "env=reacher", f"profile.episodes={episodes}",
f"env.learning_starts={LEARNING_STARTS}",
            f"torch_threads={threads}", f"seed={seed}", "logging.progress_bar=false",
            "profile.checkpoint_every=100000", f"results_dir={tmp}", "device=cpu", *extra]))
        run_dir = train(cfg)
        df = pd.read_csv(run_dir / EPISODES)
    start = df[df["env_steps"] == LEARNING_STARTS].iloc[0]
    end = df.iloc[-1]
    return float((end["env_steps"] - start["env_steps"]) / (end["wall_time"] - start["wall_time"]))


# The loop's parts, in the order a step runs them: (label, owner, method). "env.step" is
# timed on the environment instance the loop builds (erci.train.make_env's result).
LOOP_PARTS = (("action selection", "agent", "act"), ("env step", "env", "step"),
              ("replay add", "buffer", "add"), ("batch draw (sampler)", "buffer", "draw"),
              ("batch gather (to tensors)", "buffer", "batch"), ("update", "agent", "update"),
              ("priority update", "buffer", "update_priorities"))


class LoopClock:
    """Wall time per call of each part of the real training loop (erci.train), counted
    from the first gradient step to the last; the rest of that window is "everything
    else" (the loop's own Python: noise, clipping, bookkeeping, episode rows)."""

    def __init__(self) -> None:
        self.spent = {label: 0.0 for label, _, _ in LOOP_PARTS}
        self.on = False
        self.t_first = self.t_last = 0.0
        self.updates = 0

    def wrap(self, label: str, fn: Callable) -> Callable:
        is_update = label == "update"

        def timed(*args, **kwargs):
            t = time.perf_counter()
            if is_update and not self.on:
                self.on, self.t_first = True, t
            out = fn(*args, **kwargs)
            t1 = time.perf_counter()
            if self.on:
                self.spent[label] += t1 - t
                self.t_last = t1  # the window ends with the last timed call (the last priority update)
            if is_update:
                self.updates += 1
            return out
        return timed

    def per_step_ms(self) -> dict[str, float]:
        window = self.t_last - self.t_first
        out = {k: v / self.updates * 1e3 for k, v in self.spent.items()}
        out["everything else"] = (window - sum(self.spent.values())) / self.updates * 1e3
        out["step (total)"] = window / self.updates * 1e3
        return out


@contextlib.contextmanager
def clocked_loop(clock: LoopClock) -> Iterator[None]:
    """Patch the agent's, the replay buffer's and the environment's methods with
    ``clock``'s timers for the duration (one call of ``train``)."""
    import erci.train as train_mod
    from erci.agents import TD3Agent
    from erci.replay import ReplayBuffer

    owners = {"agent": TD3Agent, "buffer": ReplayBuffer}
    saved = [(owners[o], m, getattr(owners[o], m)) for _, o, m in LOOP_PARTS if o in owners]
    make_env = train_mod.make_env

    def timed_env(cfg):  # type: ignore[no-untyped-def]
        env = make_env(cfg)
        env.step = clock.wrap("env step", env.step)
        return env

    for label, owner, method in LOOP_PARTS:
        if owner in owners:
            setattr(owners[owner], method, clock.wrap(label, getattr(owners[owner], method)))
    train_mod.make_env = timed_env
    try:
        yield
    finally:
        train_mod.make_env = make_env
        for cls, method, fn in saved:
            setattr(cls, method, fn)


def loop_breakdown(steps: int, threads: int, reps: int) -> dict[str, float]:
    """Medians over ``reps`` runs (seeds 0..reps-1) of :class:`LoopClock`'s ms per step for
    our default TD3 on Reacher-v5, uniform replay."""
    per: dict[str, list[float]] = {}
    for rep in range(reps):
        clock = LoopClock()
        with clocked_loop(clock):
            ours(steps, threads, rep)
        for k, v in clock.per_step_ms().items():
            per.setdefault(k, []).append(v)
    return {k: statistics.median(v) for k, v in per.items()}


def print_loop_breakdown(steps: int, threads: int, reps: int) -> None:
    br = loop_breakdown(steps, threads, reps)
    total = br["step (total)"]
    print(f"\nwhere our loop spends a step (TD3, Reacher-v5, uniform, {threads} thread(s), "
          f"{steps - LEARNING_STARTS} update steps, medians of {reps}):")
    for k, v in br.items():
        share = "" if k == "step (total)" else f"  {100 * v / total:5.1f} %"
        print(f"  {k:26s} {v:6.3f} ms{share}")


def sb3(steps: int, threads: int, seed: int) -> float:
    import gymnasium as gym
    from stable_baselines3 import TD3
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.noise import NormalActionNoise

    class Clock(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.t0: float | None = None
            self.t1 = 0.0

        def _on_step(self) -> bool:
            if self.num_timesteps == LEARNING_STARTS:
                self.t0 = time.perf_counter()
            self.t1 = time.perf_counter()
            return True

    torch.set_num_threads(threads)
    env = gym.make("Reacher-v5")
    model = TD3("MlpPolicy", env, learning_rate=3e-4, buffer_size=1_000_000,
                learning_starts=LEARNING_STARTS, batch_size=256, tau=0.005, gamma=0.99, train_freq=1,
                gradient_steps=1, policy_delay=2, target_policy_noise=0.2, target_noise_clip=0.5,
                action_noise=NormalActionNoise(np.zeros(2), 0.1 * np.ones(2)),
                policy_kwargs={"net_arch": [256, 256]}, seed=seed, device="cpu", verbose=0)
    clock = Clock()
    model.learn(total_timesteps=steps, callback=clock)
    assert clock.t0 is not None
    return (steps - LEARNING_STARTS) / (clock.t1 - clock.t0)


def compute_limit_ms(threads: int) -> tuple[float, float]:
    """(GFLOP/s of a 256^3 float32 matmul, the implied ms per TD3 step).

    One TD3 env step with one gradient step costs about 12 matmul-equivalents of 256^3
    (critic forward/backward for two critics, target actor and critics, and the delayed
    actor step, amortised), so 12 * 2 * 256^3 flops at the measured rate is the floor.
    """
    torch.set_num_threads(threads)
    a, b = torch.randn(256, 256), torch.randn(256, 256)
    for _ in range(50):
        a @ b
    times = []
    for _ in range(7):
        t = time.perf_counter()
        for _ in range(200):
            a @ b
        times.append((time.perf_counter() - t) / 200)
    gflops = 2 * 256**3 / statistics.median(times) / 1e9
    return gflops, 12 * 2 * 256**3 / (gflops * 1e9) * 1e3


MATMUL_OPS = ("aten::mm", "aten::addmm", "aten::bmm", "aten::baddbmm")


def update_breakdown(threads: int, n: int = 100, reps: int = 5) -> dict[str, float]:
    """Where one update's time goes, in ms per update (medians over ``reps``): ``wall``
    without the profiler; under torch.profiler, ``matmul`` (self time of the matmul
    kernels), ``other`` (all other aten ops) and ``rest`` (Python, the autograd engine and
    the profiler itself). The default agent on a Reacher-sized random batch. The matmul
    time bounds the reachable fraction of the compute limit with every other cost removed."""
    from torch.profiler import ProfilerActivity, profile

    torch.set_num_threads(threads)
    agent, batch = _reacher_agent_and_batch()
    for _ in range(50):
        agent.update(batch)
    out: dict[str, list[float]] = {"wall": [], "matmul": [], "other": [], "rest": []}
    for _ in range(reps):
        t = time.perf_counter()
        for _ in range(n):
            agent.update(batch)
        out["wall"].append((time.perf_counter() - t) / n * 1e3)
        with profile(activities=[ProfilerActivity.CPU]) as prof:
            t = time.perf_counter()
            for _ in range(n):
                agent.update(batch)
            profiled = (time.perf_counter() - t) / n * 1e3
        ops = [e for e in prof.key_averages() if e.key.startswith("aten::")]
        mm = sum(e.self_cpu_time_total for e in ops if e.key in MATMUL_OPS) / n / 1e3
        other = sum(e.self_cpu_time_total for e in ops if e.key not in MATMUL_OPS) / n / 1e3
        out["matmul"].append(mm)
        out["other"].append(other)
        out["rest"].append(profiled - mm - other)
    return {k: statistics.median(v) for k, v in out.items()}


def backward_ab(threads: int, reps: int, n: int = 200) -> dict[str, list[float]]:
    """ms per update of the default agent with autograd's backward and with the
    hand-derived one (``TD3Agent.manual_backward``; the same bits), two agents alternating
    in blocks of ``n`` updates on the same Reacher-sized batch, ``reps`` blocks each."""
    from erci.agents.td3 import TD3Agent
    from erci.config import AlgoConfig
    from erci.replay.storage import Batch

    torch.set_num_threads(threads)
    b = 256
    g = torch.Generator().manual_seed(0)
    batch = Batch(torch.randn(b, 10, generator=g), torch.rand(b, 2, generator=g) * 2 - 1, torch.randn(b, generator=g),
                  torch.randn(b, 10, generator=g), torch.zeros(b), torch.ones(b), np.arange(b))
    agents = {}
    for label, manual in (("autograd", False), ("hand-derived", True)):
        torch.manual_seed(0)
        agents[label] = TD3Agent(10, 2, AlgoConfig(), torch.device("cpu"))
        agents[label].manual_backward = manual
        for _ in range(50):
            agents[label].update(batch)
    out: dict[str, list[float]] = {k: [] for k in agents}
    for rep in range(reps):
        for label in (list(agents) if rep % 2 == 0 else list(agents)[::-1]):
            t = time.perf_counter()
            for _ in range(n):
                agents[label].update(batch)
            out[label].append((time.perf_counter() - t) / n * 1e3)
    return out


def print_backward_ab(threads: int, reps: int) -> None:
    res = backward_ab(threads, reps)
    med = {k: statistics.median(v) for k, v in res.items()}
    paired = [h / a for a, h in zip(res["autograd"], res["hand-derived"], strict=True)]
    print(f"one update, {threads} thread(s), medians of {reps} blocks of 200 (order alternated): autograd backward "
          f"{med['autograd']:.3f} ms, hand-derived {med['hand-derived']:.3f} ms: "
          f"ratio {med['hand-derived'] / med['autograd']:.3f}"
          f" (per block {', '.join(f'{r:.3f}' for r in paired)}; median {statistics.median(paired):.3f})")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--threads", type=int, default=1, help="torch threads for both (default 1)")
    ap.add_argument("--breakdown-only", action="store_true",
                    help="only the profile of one update against the compute limit")
    ap.add_argument("--loop-only", action="store_true", help="only where our training loop spends a step")
    ap.add_argument("--backward-ab", action="store_true",
                    help="only one update with autograd's backward against the hand-derived one")
    ap.add_argument("--op-table", action="store_true",
                    help="only our update against SB3's gradient step, aten op by aten op")
    ap.add_argument("--gemm", action="store_true",
                    help="only the critic's GEMMs, stacked (ours) against per critic (SB3's)")
    args = ap.parse_args()
    if args.gemm:
        print_gemm_table(args.threads, max(args.reps, 3))
        return
    if args.op_table:
        print_op_table(args.threads, args.reps)
        return
    if args.backward_ab:
        print_backward_ab(args.threads, args.reps)
        return
    if args.loop_only:
        print_loop_breakdown(args.steps, args.threads, args.reps)
        return
    if args.breakdown_only:
        print_breakdown(args.threads)
        return
    textbook = ("algo.batched_critics=false", "algo.manual_backward=false", "algo.fused_adam=false")
    runners = {"ours": lambda st, th, sd: ours(st, th, sd),
               "ours-textbook": lambda st, th, sd: ours(st, th, sd, textbook),
               "sb3": sb3}
    res: dict[str, list[float]] = {k: [] for k in runners}
    for rep in range(args.reps):
        for name, fn in runners.items():
            sps = fn(args.steps, args.threads, rep)
            res[name].append(sps)
            print(f"rep {rep}  {name:13s}  {sps:7.1f} env steps/s (during updates)", flush=True)
    med = {k: statistics.median(v) for k, v in res.items()}
    m_ours, m_sb3 = med["ours"], med["sb3"]
    print(f"\nmedian over {args.reps} reps, torch threads {args.threads}, "
          f"{args.steps - LEARNING_STARTS} update steps each:")
    for k, v in med.items():
        print(f"  {k:13s} {v:7.1f} steps/s   ({1000 / v:.2f} ms/step)")
    paired = [o / b for o, b in zip(res["ours"], res["sb3"], strict=True)]
    print(f"  ratio ours / sb3 = {m_ours / m_sb3:.2f}   (textbook path / sb3 = {med['ours-textbook'] / m_sb3:.2f}); "
          f"per rep (runs next to each other): {', '.join(f'{r:.2f}' for r in paired)}, "
          f"median {statistics.median(paired):.2f}")
    gflops, limit = compute_limit_ms(args.threads)
    print(f"  256^3 matmul: {gflops:.0f} GFLOP/s -> compute limit {limit:.2f} ms/step ({1000 / limit:.0f} steps/s); "
          f"ours reaches {limit / (1000 / m_ours):.2f} of it")
    print_loop_breakdown(args.steps, args.threads, args.reps)
    print_breakdown(args.threads)


def _sb3_trainer(seed: int) -> Callable[[], None]:
    """One SB3 TD3 gradient step (``model.train``) with the settings of :func:`sb3`, its replay
    buffer filled with LEARNING_STARTS random Reacher-v5 transitions."""
    import gymnasium as gym
    from stable_baselines3 import TD3

    env = gym.make("Reacher-v5")
    model = TD3("MlpPolicy", env, learning_rate=3e-4, buffer_size=10_000, learning_starts=LEARNING_STARTS,
                batch_size=256, tau=0.005, gamma=0.99, policy_delay=2, target_policy_noise=0.2,
                target_noise_clip=0.5, policy_kwargs={"net_arch": [256, 256]}, seed=seed, device="cpu", verbose=0)
    model.learn(total_timesteps=LEARNING_STARTS)  # fills the buffer; learning starts after it
    return lambda: model.train(gradient_steps=1, batch_size=256)


def _reacher_agent_and_batch():  # type: ignore[no-untyped-def]
    """Our default TD3 agent (seed 0) and a Reacher-sized random batch of 256."""
    from erci.agents.td3 import TD3Agent
    from erci.config import AlgoConfig
    from erci.replay.storage import Batch

    torch.manual_seed(0)
    b = 256
    agent = TD3Agent(10, 2, AlgoConfig(), torch.device("cpu"))
    batch = Batch(torch.randn(b, 10), torch.rand(b, 2) * 2 - 1, torch.randn(b), torch.randn(b, 10),
                  torch.zeros(b), torch.ones(b), np.arange(b))
    return agent, batch


def _our_trainer() -> Callable[[], None]:
    """One update of our default TD3 on a Reacher-sized random batch of 256."""
    agent, batch = _reacher_agent_and_batch()
    return lambda: agent.update(batch)


def op_table(threads: int, n: int = 200, reps: int = 5,
             profiled: int = 40) -> tuple[dict[str, float], dict[str, dict[str, float]]]:
    """Our update against SB3's gradient step, op by op: (wall ms per update, {aten op: {who:
    self ms per update}}), medians over ``reps`` blocks of ``n`` updates (``profiled`` under the
    profiler, whose bookkeeping is slow), the two alternating.
    Shows which kernels a CPU makes relatively slower (e.g. batched vs plain GEMMs)."""
    from torch.profiler import ProfilerActivity, profile

    torch.set_num_threads(threads)
    steps = {"ours": _our_trainer(), "sb3": _sb3_trainer(0)}
    for fn in steps.values():
        for _ in range(50):
            fn()
    wall: dict[str, list[float]] = {k: [] for k in steps}
    ops: dict[str, dict[str, list[float]]] = {}
    for rep in range(reps):
        for who in (list(steps) if rep % 2 == 0 else list(steps)[::-1]):
            fn = steps[who]
            t = time.perf_counter()
            for _ in range(n):
                fn()
            wall[who].append((time.perf_counter() - t) / n * 1e3)
            with profile(activities=[ProfilerActivity.CPU]) as prof:
                for _ in range(profiled):
                    fn()
            for e in prof.key_averages():
                if e.key.startswith("aten::") and e.self_cpu_time_total > 0:
                    ops.setdefault(e.key, {}).setdefault(who, []).append(e.self_cpu_time_total / profiled / 1e3)
    med_ops = {op: {who: statistics.median(v) if len(v) == reps else statistics.median(v + [0.0] * (reps - len(v)))
                    for who, v in by.items()} for op, by in ops.items()}
    return {k: statistics.median(v) for k, v in wall.items()}, med_ops


def print_op_table(threads: int, reps: int) -> None:
    wall, ops = op_table(threads, reps=reps)
    print(f"one gradient step, {threads} thread(s), medians of {reps} blocks of 200 (order alternated): "
          f"ours {wall['ours']:.3f} ms, sb3 {wall['sb3']:.3f} ms (sb3 / ours {wall['sb3'] / wall['ours']:.2f})")
    print(f"  {'aten op (self time, ms per step)':40s} {'ours':>7s} {'sb3':>7s}")
    rows = sorted(ops.items(), key=lambda kv: -sum(kv[1].values()))
    for op, by in rows[:25]:
        print(f"  {op:40s} {by.get('ours', 0.0):7.3f} {by.get('sb3', 0.0):7.3f}")
    rest = {w: sum(by.get(w, 0.0) for _, by in rows[25:]) for w in ("ours", "sb3")}
    print(f"  {'(all other aten ops)':40s} {rest['ours']:7.3f} {rest['sb3']:7.3f}")


def gemm_table(threads: int, reps: int = 7, n: int = 400) -> list[tuple[str, float, float]]:
    """The critic's GEMMs two ways, ms per call (medians of ``reps`` blocks of ``n``): stacked
    (our EnsembleCritics: one baddbmm / bmm over both critics) against per critic (two addmm /
    mm, as SB3's separate critics run them), for a 256-unit layer on a batch of 256. Says
    whether a CPU's batched GEMM is slower than its plain one."""
    torch.set_num_threads(threads)
    g = torch.Generator().manual_seed(0)
    b, k, m = 256, 256, 256
    x, w, bias = torch.randn(2, b, k, generator=g), torch.randn(2, k, m, generator=g), torch.randn(2, 1, m, generator=g)
    gout = torch.randn(2, b, m, generator=g)
    xs, bs = [x[i].clone() for i in range(2)], [bias[i, 0].clone() for i in range(2)]
    ws = [w[i].t().contiguous() for i in range(2)]  # nn.Linear's (out, in) weight
    gs = [gout[i].clone() for i in range(2)]
    cases: list[tuple[str, Callable[[], object], Callable[[], object]]] = [
        ("forward (baddbmm vs 2 addmm)", lambda: torch.baddbmm(bias, x, w),
         lambda: [torch.addmm(bs[i], xs[i], ws[i].t()) for i in range(2)]),
        ("weight grad (bmm x^T g vs 2 mm)", lambda: torch.bmm(x.transpose(1, 2), gout),
         lambda: [torch.mm(gs[i].t(), xs[i]) for i in range(2)]),
        ("input grad (bmm g W^T vs 2 mm)", lambda: torch.bmm(gout, w.transpose(1, 2)),
         lambda: [torch.mm(gs[i], ws[i]) for i in range(2)]),
    ]
    out = []
    for label, stacked, split in cases:
        times: dict[str, list[float]] = {"stacked": [], "split": []}
        for fn in (stacked, split):
            for _ in range(50):
                fn()
        for rep in range(reps):
            for who, fn in ((("stacked", stacked), ("split", split)) if rep % 2 == 0 else
                            (("split", split), ("stacked", stacked))):
                t = time.perf_counter()
                for _ in range(n):
                    fn()
                times[who].append((time.perf_counter() - t) / n * 1e3)
        out.append((label, statistics.median(times["stacked"]), statistics.median(times["split"])))
    return out


def print_gemm_table(threads: int, reps: int) -> None:
    print(f"the critic's GEMMs, 256x256 layer, batch 256, both critics, {threads} thread(s), medians of {reps}:")
    for label, stacked, split in gemm_table(threads, reps):
        print(f"  {label:34s} stacked {stacked:.4f} ms, per critic {split:.4f} ms: "
              f"stacked / split {stacked / split:.2f}")


def print_breakdown(threads: int) -> None:
    br = update_breakdown(threads)
    _, limit = compute_limit_ms(threads)
    print(f"  one update (no env, no replay), {threads} thread(s), medians of 5: {br['wall']:.2f} ms; under the "
          f"profiler: matmul kernels {br['matmul']:.2f} ms, other aten ops {br['other']:.2f} ms, the rest "
          f"(Python, autograd engine, profiler) {br['rest']:.2f} ms")
    print(f"  compute limit {limit:.2f} ms: the matmul kernels alone reach {limit / br['matmul']:.2f} of it, "
          f"the update {limit / br['wall']:.2f}")


if __name__ == "__main__":
    main()
