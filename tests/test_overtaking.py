"""The overtaking study: seeded generation, all outcome kinds, analysis and figures."""

from __future__ import annotations

import collections
import json

import numpy as np
import pytest
from PIL import Image

from erci.explain.figures import label_spot, segment_distance
from erci.explain.overtaking import generate
from erci.explain.overtaking_report import draw_graphs, graph_nodes, write_study


@pytest.fixture(scope="module")
def instances():
    # the 80 that test_small_set_analysis_and_figures analyses (make figure4 generates 300;
    # seed 0's first 80 already hold all three outcomes: 69 overtakes, 9 collisions, 2 aborts)
    return generate(80, seed=0)


def test_seeded_instances_with_all_outcomes(instances):
    assert len(instances) == 80
    kinds = collections.Counter(i.kind for i in instances)
    assert set(kinds) == {"overtake", "abort", "collision"}, kinds
    assert all(i.actions.shape[1] == 2 and np.abs(i.actions).max() <= 1 for i in instances)
    crashed = [i.outcome for i in instances if i.kind == "collision"]
    clean = [i.outcome for i in instances if i.kind == "overtake"]
    assert max(crashed) < min(clean), "the collision penalty must separate outcomes"
    again = generate(4, seed=0)
    for a, b in zip(again, instances[:4], strict=True):
        assert np.array_equal(a.actions, b.actions) and a.outcome == b.outcome


def test_small_set_analysis_and_figures(instances, tmp_path):
    small = instances
    rec = write_study(small, tmp_path)  # one analysis (raises if it fell back), as make figure4 runs it
    assert rec["fallback"] is None
    assert any(v != 0 for v in rec["tscf_strength"].values()), "some TSCF must have a path to the outcome"
    assert rec["n_episodes"] == 80
    for name, min_w in (("figure4a_trajectory", 1000), ("figure4b_pag_dag", 1200), ("figure3_resolution", 1200)):
        path = tmp_path / f"{name}.png"
        assert path.stat().st_size > 20_000
        with Image.open(path) as im:
            assert im.format == "PNG" and im.size[0] >= min_w and im.size[1] >= 400
        assert (tmp_path / f"{name}.pdf").stat().st_size > 5_000
    text = (tmp_path / "explanation.md").read_text()
    assert "| TSCF |" in text and "the outcome most" in text
    # the readings Figure 4b names the TSCFs by come from the instances' actions and are
    # saved with the record, so the figure can be redrawn from analysis.json alone
    names = [t["name"] for t in rec["tscfs"]]
    assert sorted(rec["readings"]) == sorted(names)
    for name in names:
        reading = rec["readings"][name]
        assert reading.split(", ")[0] in ("keep lane", "move left", "move right")
        assert f"| {name} | {reading} |" in text
    saved = json.loads((tmp_path / "analysis.json").read_text())
    assert saved["readings"] == rec["readings"]
    again = tmp_path / "again"
    draw_graphs(saved, again)
    without = tmp_path / "without"
    draw_graphs({k: v for k, v in saved.items() if k != "readings"}, without)
    assert (again / "figure4b_pag_dag.png").read_bytes() == (tmp_path / "figure4b_pag_dag.png").read_bytes()
    assert (without / "figure4b_pag_dag.png").read_bytes() != (again / "figure4b_pag_dag.png").read_bytes()


def test_figure4b_draws_the_factor_without_edges():
    rec = {"tscfs": [{"name": "F1", "presence_rate": 1.0}, {"name": "F2", "presence_rate": 0.8},
                     {"name": "F3", "presence_rate": 0.0}],
           "variables": ["F2", "R"]}
    nodes, notes = graph_nodes(rec)
    assert nodes == ["F1", "F2", "F3", "R"]
    assert "every instance" in notes["F1"] and notes["F3"] == "no edge" and "F2" not in notes


def test_edge_labels_stay_off_crossings():
    # two edges crossing at their midpoints (0, 0): the label of each must sit away from the other
    a0, a1 = np.array([-1.0, -1.0]), np.array([1.0, 1.0])
    b0, b1 = np.array([-1.0, 1.0]), np.array([1.0, -1.0])
    spot = label_spot(a0, a1, [(b0, b1)], nodes=[], placed=[])
    assert segment_distance(spot, b0, b1) > 0.2
    assert segment_distance(spot, a0, a1) == pytest.approx(0.07, abs=1e-9)  # beside its own edge
    # a second label avoids the first
    other = label_spot(b0, b1, [(a0, a1)], nodes=[], placed=[spot])
    assert np.linalg.norm(other - spot) > 0.2


def test_the_study_runs_the_settings_of_the_committed_figure_4():
    """The study states only where it differs from the causal defaults; if a default moves,
    this names the setting that would change the committed Figure 4."""
    from erci.explain.overtaking import study_config

    pinned = {"ticc_window": 1, "ticc_clusters": 4, "ticc_sparsity": 0.11, "ticc_switch_cost": 8.0,
              "ticc_max_iter": 100, "n_tscf": 4, "dtw_max_iter": 10, "dtw_max_fit": 300, "dtw_radius": None,
              "dtw_impl": "tslearn", "alpha": 0.05, "penalty_discount": 1.0, "min_episodes": 10,
              "min_presence": 0.0}
    cfg = study_config()
    assert {k: getattr(cfg, k) for k in pinned} == pinned
    assert study_config({"n_tscf": 3}).n_tscf == 3
