"""The files of a run survive a kill at any moment: episodes.csv is rewritten atomically on
resume, and checkpoints carry every RNG the run draws from (CUDA's too)."""

from __future__ import annotations

import csv

import numpy as np
import pytest
import torch

import erci.run.episodes as results
from erci.run import checkpoint as ckpt
from erci.run.episodes import EpisodeLog, read_rows


def _write(path, n: int) -> None:
    log = EpisodeLog(path, keep_rows=0)
    for ep in range(n):
        log.append({"episode": ep, "env_steps": 10 * ep, "return": -float(ep), "length": 10})
    log.close()


def test_resume_keeps_the_first_rows(tmp_path):
    path = tmp_path / "episodes.csv"
    _write(path, 5)
    log = EpisodeLog(path, keep_rows=3)
    log.append({"episode": 3, "env_steps": 99, "return": 1.5, "length": 10})
    log.close()
    header, rows = read_rows(path)
    assert header[:4] == ["episode", "env_steps", "return", "length"]
    assert [r[:3] for r in rows] == [["0", "0", "-0.0"], ["1", "10", "-1.0"], ["2", "20", "-2.0"], ["3", "99", "1.5"]]
    assert not list(tmp_path.glob("*.tmp"))


def test_a_kill_during_the_resume_rewrite_leaves_the_file_whole(tmp_path, monkeypatch):
    path = tmp_path / "episodes.csv"
    _write(path, 5)
    before = path.read_bytes()
    real_writer = csv.writer

    class DiesMidway:
        """A csv writer whose process dies after writing part of the rows."""

        def __init__(self, f, *a, **kw) -> None:
            self._w = real_writer(f, *a, **kw)
            self._f = f

        def writerow(self, row):
            return self._w.writerow(row)

        def writerows(self, rows):
            self._w.writerow(rows[0])
            self._f.flush()
            raise KeyboardInterrupt("killed")

    monkeypatch.setattr(results.csv, "writer", DiesMidway)
    with pytest.raises(KeyboardInterrupt):
        EpisodeLog(path, keep_rows=4)
    assert path.read_bytes() == before


def test_rng_state_round_trips_and_records_cuda():
    rng = np.random.default_rng(3)
    state = ckpt.rng_state(rng)
    # one entry per visible GPU (none on a CPU machine); always present in new checkpoints
    assert isinstance(state["cuda"], list) and len(state["cuda"]) == torch.cuda.device_count()
    a = (rng.standard_normal(3), torch.rand(3))
    ckpt.restore_rng(rng, state)
    b = (rng.standard_normal(3), torch.rand(3))
    assert np.array_equal(a[0], b[0]) and torch.equal(a[1], b[1])


def test_checkpoint_rng_state_of_an_older_version_still_loads():
    rng = np.random.default_rng(3)
    state = ckpt.rng_state(rng)
    state.pop("cuda")  # checkpoints written before CUDA states were saved
    ckpt.restore_rng(rng, state)


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device")
def test_cuda_generator_is_restored():
    rng = np.random.default_rng(0)
    torch.cuda.manual_seed_all(1)
    state = ckpt.rng_state(rng)
    first = torch.randn(4, device="cuda")
    torch.cuda.manual_seed_all(2)
    ckpt.restore_rng(rng, state)
    assert torch.equal(torch.randn(4, device="cuda"), first)


def test_a_damaged_row_the_checkpoint_covers_is_refused_on_resume_and_by_the_reader(tmp_path):
    """The fault probe of issue 42: a disk that filled cut the end off a row the
    checkpoint already covers. Resume refuses it naming the file and line (it used to keep
    the row with its last columns empty), and so does the analysis' reader."""
    from erci.analysis.runs import load_episodes

    path = tmp_path / "episodes.csv"
    log = EpisodeLog(path, keep_rows=0)
    for ep in range(6):
        log.append({"episode": ep, "env_steps": 50 * ep, "return": -1.0 / (ep + 1), "length": 50,
                    "wall_time": 0.5 * ep, "mu": 0.5 - 0.01 * ep, "causal_weight_entropy": 0.9876543210123,
                    "failed_refreshes": 0.0})
    log.close()
    lines = path.read_text().splitlines(keepends=True)
    lines[3] = lines[3][:-21] + "\n"  # episode 2's row, 20 bytes short: its last columns are gone
    path.write_text("".join(lines))
    with pytest.raises(RuntimeError, match=r"episodes\.csv: line 4 \(episode 2\), covered by the checkpoint, is "
                                           r"damaged \(\d+ fields where the header has 10"):
        EpisodeLog(path, keep_rows=5)
    assert "".join(lines) == path.read_text()  # refused before anything was rewritten
    with pytest.raises(ValueError, match=r"episodes\.csv: line 4 \(episode 2\) is damaged"):
        load_episodes(tmp_path)
    # every consumer reads it through the one reader (erci.run.episodes.read_episodes)
    from erci.analysis import causal_stats, readings
    from erci.explain import report

    run = tmp_path / "paper" / "reacher" / "td3-erci" / "seed_0"
    run.mkdir(parents=True)
    (run / "episodes.csv").write_text(path.read_text())
    (run / "summary.json").write_text("{}")
    for call in (lambda: causal_stats.ess_summary(tmp_path / "paper"),
                 lambda: readings.causal_diagnostics(tmp_path / "paper" / "reacher"),
                 lambda: report._training_figure(run, [], tmp_path)):
        with pytest.raises(ValueError, match=r"line 4 \(episode 2\) is damaged"):
            call()
    # the same cut after the checkpoint's rows is a kill mid-write: dropped, written again
    EpisodeLog(path, keep_rows=2).close()
    assert len(read_rows(path)[1]) == 2


def test_rows_out_of_sequence_or_not_numbers_are_damaged():
    header = ["episode", "env_steps", "return", "length"]
    assert results.damaged_row(header, [["0", "1", "2.0", "1"], ["1", "2", "1.5", "1"]]) is None
    assert results.damaged_row(header, [["0", "1", "2.0", "1"], ["2", "2", "1.5", "1"]])[0] == 1
    assert "not a number" in results.damaged_row(header, [["0", "1", "2.0x", "1"]])[1]
    assert "empty" in results.damaged_row(header, [["0", "1", "", "1"]])[1]
    # the first damaged row is named, whichever kind of damage comes first; within a row the
    # field count, the episode and the empty columns are named before a non-number
    whole = [[str(n), "1", "2.0", "1"] for n in range(6)]
    text, short = [*whole[:2], ["2", "1", "nan(1)", "1"], *whole[3:]], [*whole[:4], ["4", "1"], whole[5]]
    assert results.damaged_row(header, text) == (2, "column 'return' holds 'nan(1)', not a number")
    assert results.damaged_row(header, [*text[:4], *short[4:]]) == (2, "column 'return' holds 'nan(1)', not a number")
    assert results.damaged_row(header, [*short[:4], ["4", "1"], ["5", "x", "y", "z"]])[0] == 4
    assert results.damaged_row(header, [*whole[:3], ["3", "1", "", "x"]]) == (3, "column 'return' is empty")
    assert results.damaged_row(header, [*whole[:3], ["4", "x", "1", "1"]])[1] == "episode '4' where episode 3 belongs"
    # what float() takes is a number (nan, inf, whitespace, underscores); what it refuses is not
    assert results.damaged_row(header, [["0", " 1 ", "nan", "1_0"], ["1", "-inf", "1e5", ".5"]]) is None
    assert results.damaged_row(header, [["0", "1", "NA", "1"]])[1] == "column 'return' holds 'NA', not a number"


def test_the_analyses_config_reader_gives_what_yaml_safe_load_gives(tmp_path, capsys):
    # erci.analysis.runs.recorded parses with libyaml's parser where PyYAML has it: the
    # committed cells' config.yaml read back as safe_load reads them, value for value
    import yaml

    from erci.analysis.runs import _SAFE_LOADER, recorded
    from tests.conftest import ROOT

    assert _SAFE_LOADER is (yaml.CSafeLoader if yaml.__with_libyaml__ else yaml.SafeLoader)

    paths = sorted((ROOT / "results" / "reference" / "raw" / "paper" / "reacher").glob("*/seed_0/config.yaml"))
    assert len(paths) >= 8
    for path in paths:
        assert recorded(path.parent) == yaml.safe_load(path.read_text()), path
    (tmp_path / "config.yaml").write_text("config: [unclosed\n")
    assert recorded(tmp_path) == {}
    assert "config.yaml: unreadable" in capsys.readouterr().err


def test_an_analysis_reads_each_run_file_once_and_a_changed_one_again(tmp_path, monkeypatch):
    # erci.run.memo: inside memoised_reads (an analysis's entry point) a run's episodes.csv
    # and config.yaml are parsed once; each caller gets its own copy, a file changed since
    # is parsed again, and outside the block every call parses
    import pandas as pd

    import erci.analysis.runs as runs
    from erci.run.memo import memoised_reads, memoising

    _write(tmp_path / "episodes.csv", 4)
    (tmp_path / "config.yaml").write_text("config: {seed: 3}\n")
    parsed: list[str] = []
    real_csv, real_yaml = results._read_episodes, runs._read_config
    monkeypatch.setattr(results, "_read_episodes", lambda p: parsed.append(p.name) or real_csv(p))
    monkeypatch.setattr(runs, "_read_config", lambda p: parsed.append(p.name) or real_yaml(p))

    results.read_episodes(tmp_path), runs.recorded(tmp_path), results.read_episodes(tmp_path)
    assert parsed == ["episodes.csv", "config.yaml", "episodes.csv"]
    parsed.clear()
    with memoised_reads():
        first = results.read_episodes(tmp_path)
        first.loc[0, "return"] = 99.0  # a caller's edit stays its own
        cfg = runs.recorded(tmp_path)
        cfg["config"]["seed"] = 7
        with memoised_reads():  # a nested block shares the memo
            assert results.read_episodes(tmp_path)["return"].tolist() == [-0.0, -1.0, -2.0, -3.0]
            assert runs.recorded(tmp_path) == {"config": {"seed": 3}}
        assert parsed == ["episodes.csv", "config.yaml"]
        _write(tmp_path / "episodes.csv", 6)
        assert len(results.read_episodes(tmp_path)) == 6
        assert parsed == ["episodes.csv", "config.yaml", "episodes.csv"]
    parsed.clear()
    assert len(results.read_episodes(tmp_path)) == 6 and parsed == ["episodes.csv"]  # the memo ended

    @memoising
    def twice() -> pd.DataFrame:
        return pd.concat([results.read_episodes(tmp_path), results.read_episodes(tmp_path)])

    parsed.clear()
    assert len(twice()) == 12 and parsed == ["episodes.csv"]
    # a read that raised is not kept: it raises again, naming the file
    (tmp_path / "episodes.csv").write_text("episode,env_steps,return,length\n0,1,x,1\n")
    with memoised_reads():
        for _ in range(2):
            with pytest.raises(ValueError, match="episodes.csv: line 2"):
                results.read_episodes(tmp_path)
