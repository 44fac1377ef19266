"""AS, BS, SAS and ACS on hand-made return sequences."""

from __future__ import annotations

import math

import numpy as np
import pytest

from erci.analysis.metrics import compute, moving_average


def test_hand_computed_sequence():
    g = np.array([0, 0, 0, 10, 10, 10], dtype=float)
    m = compute(g, env_steps=np.arange(1, 7) * 50, window=2)
    assert m.AS == 5.0
    assert moving_average(g, 2).tolist() == [0, 0, 5, 10, 10]
    assert m.BS == 10.0
    assert m.SAS == 4.0            # MA over episodes 3-4 is the first >= 5
    assert m.SAS_steps == 200.0    # env steps at the end of episode 4
    assert pytest.approx(0 + 0 + 0 + 10 / 4 + 20 / 5 + 30 / 6) == m.ACS


def test_negative_returns():
    g = np.array([-50.0, -40.0, -30.0, -20.0, -10.0])
    m = compute(g, window=2)
    assert m.AS == -30.0
    assert m.BS == -15.0
    assert m.SAS == 4.0  # MA(3,4) = -25 >= -30; MA(2,3) = -35 is not
    assert pytest.approx(-50 - 45 - 40 - 35 - 30) == m.ACS


def test_average_never_reached_gives_nan():
    # With a window as long as the run, MA is a single value equal to AS: reached at N.
    assert compute(np.array([3.0, 1.0, 2.0]), window=3).SAS == 3.0
    # A late spike: the full-window MAs never reach the mean that the spike lifts.
    g = np.array([0.0] * 9 + [100.0])
    m = compute(g, window=3)
    assert m.AS == 10.0 and pytest.approx(100 / 3) == m.BS
    assert m.SAS == 10.0
    # Mass at both ends: every full window of 3 holds at most one spike (3.33 < AS = 4).
    g2 = np.array([10.0, 0, 0, 0, 10.0])
    m2 = compute(g2, window=3)
    assert m2.AS == 4.0 and pytest.approx(10 / 3) == m2.BS
    assert math.isnan(m2.SAS) and math.isnan(compute(g2, np.arange(6), window=3).SAS_steps)


def test_ties_reach_the_average():
    m = compute(np.full(12, 7.0), window=10)
    assert m.AS == m.BS == 7.0
    assert m.SAS == 10.0  # the first full window already equals the average
    assert pytest.approx(84.0) == m.ACS


def test_short_run_uses_one_window():
    m = compute(np.array([1.0, 2.0, 3.0]), window=10)
    assert m.BS == 2.0 and m.SAS == 3.0


def test_bad_input():
    with pytest.raises(ValueError):
        compute(np.array([]))
    with pytest.raises(ValueError):
        compute(np.array([1.0, np.nan]))
