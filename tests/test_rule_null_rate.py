"""scripts/rule_null_rate.py: the verdict rule's rate of decided outcomes under the null,
exact at 5 seeds per arm in one environment (every rank interleaving equally likely)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from erci.analysis.verdict import probability_of_improvement
from tests.conftest import load_script


def load():
    return load_script("scripts/rule_null_rate.py")


def test_the_interleavings_are_every_split_of_the_ranks_once():
    m = load()
    splits = m.interleavings(3, 2)
    assert len(splits) == math.comb(5, 3) == 10
    assert len({tuple(a) for a, _ in splits}) == 10
    for a, b in splits:
        assert sorted(np.concatenate([a, b])) == [0, 1, 2, 3, 4] and a.size == 3 and b.size == 2


def test_the_exact_null_rate_at_five_seeds_is_symmetric_and_above_the_nominal_rate(capsys):
    m = load()
    assert m.main([]) == 0
    out = capsys.readouterr().out
    assert "exact over all 252 interleavings" in out
    # A wholly above B (P = 1) is decided, the same split mirrored is contradicted
    assert m.decide([np.arange(5.0, 10.0)], [np.arange(5.0)], 2000, 0) == "reproduced"
    assert m.decide([np.arange(5.0)], [np.arange(5.0, 10.0)], 2000, 0) == "contradicted"
    assert "  reproduced: 0.0476 (12 of 252)" in out and "  contradicted: 0.0476 (12 of 252)" in out


def test_bad_arguments_are_refused():
    m = load()
    with pytest.raises(SystemExit):
        m.main(["--seeds", "0", "5"])


def test_at_five_seeds_the_rule_is_a_one_sided_exact_rank_test_at_p_0048():
    # reproduced exactly where P(A > B) >= 0.84 (21 of 25 pairs): the 12 most extreme of 252
    m = load()
    for k, (a, b) in enumerate(m.interleavings(5, 5)):
        poi = probability_of_improvement(a, b)
        expected = "reproduced" if poi >= 0.84 - 1e-9 else (
            "contradicted" if poi <= 0.16 + 1e-9 else "not reproduced at this scale")
        assert m.decide([a], [b], 10_000, seed=k) == expected, (a, b, poi)
