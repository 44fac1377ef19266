"""highway-env's kinematics observation without pandas, bit for bit the same numbers.

``KinematicObservation.observe`` builds a pandas DataFrame from the vehicles' feature
dicts, normalises and clips it column by column and converts it back to an array: about
3.4 ms per step on this project's machine, 18 % of a highway-fast-v0 step, where the
numbers themselves take 0.2 ms. :class:`ArrayKinematicObservation` computes the same
float64 values with the same operations in the same order (highway-env's ``lmap``, then
``np.clip``) on an array, then the same float32 cast, and draws the "shuffled" order from
the environment's generator exactly as the library does. Everything else (which vehicles
are observed, in which order, their features) is the library's own code.
``tests/test_envs.py`` steps an environment built both ways with the same actions and
checks every observation, reward and ending equal.

Only an observation of exactly highway-env's ``KinematicObservation`` class is replaced
(not a subclass, whose ``observe`` may differ); highway-env rebuilds the observation at
every reset, so :func:`install` hooks its ``define_spaces``.
"""

from __future__ import annotations

import types
from typing import Any

import numpy as np
import pandas as pd
from highway_env import utils
from highway_env.envs.common.observation import KinematicObservation


class ArrayKinematicObservation(KinematicObservation):
    """``KinematicObservation`` with ``observe`` computed on an array instead of a DataFrame."""

    def observe(self) -> np.ndarray:
        if not self.env.road:
            return np.zeros(self.space().shape)
        ego = self.observer_vehicle
        rows = [ego.to_dict()]
        close = self.env.road.close_objects_to(ego, self.env.PERCEPTION_DISTANCE, count=self.vehicles_count - 1,
                                               see_behind=self.see_behind, sort=self.order == "sorted",
                                               vehicles_only=not self.include_obstacles)
        if close:
            origin = ego if not self.absolute else None
            rows += [v.to_dict(origin, observe_intentions=self.observe_intentions)
                     for v in close[-self.vehicles_count + 1:]]
        # a feature an object lacks (obstacles have no heading or lane offsets) is NaN, as
        # pandas makes it when it aligns the records
        obs = np.array([[row.get(f, np.nan) for f in self.features] for row in rows], dtype=np.float64)
        if self.normalize:
            if not self.features_range:
                # the library derives the default ranges from the road on first use
                self.normalize_obs(pd.DataFrame(columns=self.features))
            for j, feature in enumerate(self.features):
                if feature in self.features_range:
                    lo, hi = self.features_range[feature]
                    obs[:, j] = utils.lmap(obs[:, j], [lo, hi], [-1, 1])
                    if self.clip:
                        obs[:, j] = np.clip(obs[:, j], -1, 1)
        if obs.shape[0] < self.vehicles_count:
            obs = np.vstack([obs, np.zeros((self.vehicles_count - obs.shape[0], len(self.features)))])
        if self.order == "shuffled":
            self.env.np_random.shuffle(obs[1:])
        return obs.astype(self.space().dtype)


def _swap(observation: Any) -> None:
    if type(observation) is KinematicObservation:
        observation.__class__ = ArrayKinematicObservation


def install(env: Any) -> None:
    """Make a highway-env environment (its ``unwrapped``) use :class:`ArrayKinematicObservation`
    now and after every reset."""
    unwrapped = env.unwrapped
    # a method bound to the instance (not a closure over it): highway-env deep-copies
    # environments (planners, simplify()), and a copy must rebuild its own spaces
    unwrapped.define_spaces = types.MethodType(_define_spaces_then_swap, unwrapped)
    _swap(unwrapped.observation_type)


def _define_spaces_then_swap(self: Any) -> None:
    type(self).define_spaces(self)
    _swap(self.observation_type)
