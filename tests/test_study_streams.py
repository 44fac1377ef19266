"""scripts/dose_study.py's streams are the registered plans (docs/results-dose.md,
docs/results-paper.md "Seeds where they decide", docs/protocol.md "The Racetrack pilot"):
no cell twice, the registered counts, seed-major order where a prefix must stay balanced."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

from scripts import dose_study


def cells():
    return [c for stream in dose_study.streams().values() for c in stream]


def key(c):
    return (c.group, c.name, c.env, c.algo, c.seed, c.run_glob())


def test_no_cell_is_run_twice_and_each_has_its_own_directory():
    dup = [k for k, n in Counter(map(key, cells())).items() if n > 1]
    assert dup == []
    dirs = Counter(str(c.results_dir(Path("/r")) / "paper" / c.env / c.run_glob()) for c in cells())
    assert [d for d, n in dirs.items() if n > 1] == []


def test_the_registered_seed_counts():
    seeds = [c for c in cells() if c.group == "seeds"]
    per_arm = Counter((c.env, c.run_glob().split("/")[0]) for c in seeds)
    assert per_arm[("highway", "td3-erci")] == 10 and per_arm[("highway", "td3-uniform")] == 5  # + AMD TD3 5-9
    assert per_arm[("humanoid", "td3-per")] == 20 and per_arm[("humanoid", "td3-perci")] == 20


def test_humanoid_seeds_run_seed_major_so_that_any_prefix_is_balanced():
    order = [c for c in dose_study.streams()["reacher"] if c.group == "seeds"]
    for i in range(len(order) + 1):
        n = Counter(c.run_glob().split("/")[0] for c in order[:i])
        assert abs(n["td3-per"] - n["td3-perci"]) <= 1


def test_the_racetrack_pilot_is_capped_apart_and_balanced():
    pilot = dose_study.streams()["racetrack"]
    assert {c.group for c in pilot} == {"racetrack_pilot"}
    assert all("env.max_episode_steps=300" in c.overrides for c in pilot)
    ddpg, td3 = pilot[:10], pilot[10:]  # the DDPG pair first; TD3 only behind the cost gate
    assert Counter(c.run_glob().split("/")[0] for c in ddpg) == {"ddpg-uniform": 5, "ddpg-erci": 5}
    assert Counter(c.run_glob().split("/")[0] for c in td3) == {"td3-uniform": 5, "td3-erci": 5}
    assert not any(c.cost_gate for c in ddpg) and all(c.cost_gate for c in td3)
    for part in (ddpg, td3):
        assert [c.seed for c in part] == sorted(c.seed for c in part)
    assert "env.max_episode_steps=300" in pilot[0].command(Path("/r"))


def test_the_pilots_td3_pair_runs_only_if_a_ddpg_cell_costs_at_most_one_core_hour(tmp_path, monkeypatch):
    import json

    monkeypatch.setattr(dose_study, "REFERENCE", tmp_path / "reference")  # nothing committed
    pilot = dose_study.streams()["racetrack"]
    td3 = pilot[10]

    def finish(cell, hours: float) -> None:
        d = cell.results_dir(tmp_path) / "paper" / cell.env / cell.run_glob()
        d.mkdir(parents=True, exist_ok=True)
        (d / "summary.json").write_text(json.dumps({"wall_time": 3600 * hours}))

    assert "10 of the 10 DDPG pilot cells have not finished" in td3.gate_closed(tmp_path)
    for cell, h in zip(pilot[:9], [0.5, 0.6, 0.7, 0.8, 0.9, 1.2, 1.3, 1.4, 1.5], strict=True):
        finish(cell, h)
    # decided only once every DDPG cell has finished, so a later one never cuts the pair
    assert "1 of the 10 DDPG pilot cells have not finished" in td3.gate_closed(tmp_path)
    finish(pilot[9], 1.6)
    assert "costs a median 1.05 core-hours over 10 cells" in td3.gate_closed(tmp_path)
    finish(pilot[9], 0.4)  # median of the ten now 0.85 h: the pair runs
    assert td3.gate_closed(tmp_path) is None
    assert pilot[0].gate_closed(tmp_path) is None  # DDPG cells are never gated


def test_a_cell_another_process_trains_is_left_to_it_and_the_next_one_runs(tmp_path, monkeypatch, capsys):
    # two processes on one stream: the cell whose lock is held is skipped (erci.train exits
    # 75 at once), the next one trains; the real command, at the smoke profile
    import sys

    from erci.run.lock import run_lock
    from erci.train import LOCKED_EXIT

    assert dose_study.LOCKED_EXIT == LOCKED_EXIT

    class Smoke(dose_study.Cell):
        def command(self, root: Path) -> list[str]:
            return [sys.executable, "-m", "erci.train", "profile=smoke", "env=pendulum", f"algo={self.algo}",
                    *self.overrides, f"seed={self.seed}", f"results_dir={self.results_dir(root)}",
                    "logging.progress_bar=false"]

    pair = [Smoke("racetrack_pilot", "", "pendulum", "td3", s, ("buffer=uniform",)) for s in (0, 1)]
    monkeypatch.setattr(dose_study, "streams", lambda: {"racetrack": pair})
    held = pair[0].results_dir(tmp_path) / "smoke" / "pendulum" / "td3-uniform" / "seed_0"
    with run_lock(held):
        assert dose_study.main(["--stream", "racetrack", "--results", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "[1/2] racetrack_pilot/- pendulum td3-uniform/seed_0: skipped, another process trains it" in out
    assert "1 cell(s) left to the processes training them" in out
    assert (pair[1].results_dir(tmp_path) / "smoke" / "pendulum" / "td3-uniform" / "seed_1" / "summary.json").exists()
    assert not (held / "summary.json").exists()


def test_the_groups_make_study_add_commits_cover_every_cell():
    groups = dose_study.groups()
    assert len(groups) == len(set(groups))
    assert {str(c.results_dir(Path()).parent) for c in cells()} == set(groups)
    assert {"dose/warmup", "cross_cpu", "seeds", "readings/strength_scale_none", "racetrack_pilot"} <= set(groups)
