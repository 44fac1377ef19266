"""The four replay samplers behind one small protocol.

Every sampler answers ``sample`` with slot indices *and* importance weights (ones where
unused), so the agent always minimises the weighted TD loss. ``update_priorities`` is
a no-op where priorities are not used.

ERCI and PERCI sample from a *mixture*: with probability ``mu`` a batch element comes
from the causal weight tree (softmax of causal strengths), otherwise from the uniform /
TD-priority part. The resulting probability of slot i is exactly the paper's
``p_i = (1 - mu) * q_i + mu * w_i`` (q = 1/N for ERCI, the normalised TD priority for
PERCI), while the leaves never need an O(N) rewrite when ``mu``, ``N`` or the priority
total changes.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Protocol

import numpy as np

from erci.config import PERCI_MIXES, WEIGHT_SCOPES
from erci.replay.sum_tree import SumTree

StrengthProvider = Callable[[np.ndarray], "np.ndarray | None"]
"""Maps storage slots to causal strengths (same length), or None when the analysis
could not run; the slots then keep the mean weight."""


def curriculum_mu(eta: float, episode: int, max_episodes: int) -> float:
    """Paper Eq. 6: mu = eta * sqrt(E_max^2 - E_cur^2) / E_max (E counted in episodes,
    the first episode being E_cur = 0, so mu starts at eta and reaches 0 at E_max)."""
    e = min(max(episode, 0), max_episodes)
    return eta * math.sqrt(max_episodes**2 - e**2) / max_episodes


def linear_schedule(start: float, end: float, episode: int, max_episodes: int) -> float:
    frac = min(max(episode / max(max_episodes, 1), 0.0), 1.0)
    return start + (end - start) * frac


def importance_weights(probs: np.ndarray, size: int, beta: float) -> np.ndarray:
    """(N * P(i))^-beta normalised by the batch maximum (Schaul et al. 2016, Alg. 1)."""
    w = (size * probs) ** (-beta)
    return (w / w.max()).astype(np.float32)


class Sampler(Protocol):
    """What the training loop needs from a replay sampler."""

    name: str

    def on_add(self, index: int, size: int) -> None: ...
    def needs_data_on_add(self) -> bool: ...
    def sample(self, batch_size: int, size: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]: ...
    def update_priorities(self, indices: np.ndarray, td_abs: np.ndarray) -> None: ...
    def set_progress(self, episode: int, max_episodes: int) -> None: ...
    def stats(self, size: int) -> dict[str, float]: ...
    def state_dict(self) -> dict: ...
    def load_state_dict(self, state: dict) -> None: ...


class UniformSampler:
    """Classic experience replay: every stored transition equally likely."""

    name = "uniform"

    def on_add(self, index: int, size: int) -> None:
        pass

    def needs_data_on_add(self) -> bool:
        return False

    def sample(self, batch_size: int, size: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        return rng.integers(0, size, batch_size), np.ones(batch_size, dtype=np.float32)

    def update_priorities(self, indices: np.ndarray, td_abs: np.ndarray) -> None:
        pass

    def set_progress(self, episode: int, max_episodes: int) -> None:
        pass

    def stats(self, size: int) -> dict[str, float]:
        return {}

    def state_dict(self) -> dict:
        return {}

    def load_state_dict(self, state: dict) -> None:
        pass


class TDPriorities:
    """Proportional TD priorities p_i = (|delta_i| + eps)^alpha in a sum tree; new
    transitions enter at the largest priority seen so far."""

    def __init__(self, capacity: int, alpha: float, eps: float) -> None:
        self.tree = SumTree(capacity)
        self.alpha, self.eps = alpha, eps
        self.max_priority = 1.0

    def on_add(self, index: int) -> None:
        self.tree.set_one(index, self.max_priority**self.alpha)

    def update(self, indices: np.ndarray, td_abs: np.ndarray) -> None:
        p = np.abs(np.asarray(td_abs, dtype=np.float64)) + self.eps
        self.tree.set(indices, p**self.alpha)
        self.max_priority = max(self.max_priority, float(p.max()))

    def probs(self, indices: np.ndarray) -> np.ndarray:
        return self.tree.get(indices) / self.tree.total

    def state_dict(self) -> dict:
        import torch

        return {"leaves": torch.from_numpy(self.tree.leaves.copy()), "max_priority": self.max_priority}

    def load_state_dict(self, state: dict) -> None:
        self.tree.rebuild(state["leaves"].numpy())
        self.max_priority = float(state["max_priority"])


class PERSampler:
    """Proportional prioritized experience replay (Schaul et al. 2016)."""

    name = "per"

    def __init__(self, capacity: int, alpha: float, beta_start: float, beta_end: float, eps: float) -> None:
        self.td = TDPriorities(capacity, alpha, eps)
        self.beta_start, self.beta_end = beta_start, beta_end
        self.beta = beta_start

    def on_add(self, index: int, size: int) -> None:
        self.td.on_add(index)

    def needs_data_on_add(self) -> bool:
        return False

    def sample(self, batch_size: int, size: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        idx = self.td.tree.sample(batch_size, rng)
        return idx, importance_weights(self.td.probs(idx), size, self.beta)

    def update_priorities(self, indices: np.ndarray, td_abs: np.ndarray) -> None:
        self.td.update(indices, td_abs)

    def set_progress(self, episode: int, max_episodes: int) -> None:
        self.beta = linear_schedule(self.beta_start, self.beta_end, episode, max_episodes)

    def stats(self, size: int) -> dict[str, float]:
        return {"beta": self.beta, "mean_priority": self.td.tree.total / max(size, 1)}

    def state_dict(self) -> dict:
        return {"td": self.td.state_dict(), "beta": self.beta}

    def load_state_dict(self, state: dict) -> None:
        self.td.load_state_dict(state["td"])
        self.beta = float(state["beta"])


class TemporaryIndexBuffer:
    """Indices of the transitions added since the last causal analysis (paper: 100,000)."""

    def __init__(self, capacity: int) -> None:
        self.capacity = int(capacity)
        self.indices = np.zeros(self.capacity, dtype=np.int64)
        self.count = 0

    def push(self, index: int) -> bool:
        """Record a slot; True when the buffer has just become full."""
        self.indices[self.count] = index
        self.count += 1
        return self.count == self.capacity

    def drain(self) -> np.ndarray:
        out = self.indices[:self.count].copy()
        self.count = 0
        return out




class CausalWeights:
    """Causal replay weights w = softmax(z / T) over the stored transitions.

    ``strength`` holds the provider's strength z per slot (NaN = not analysed yet); the
    causal provider makes z scale-free (tau over the refresh's return spread, DESIGN §3).

    ``scope`` says which slots one softmax runs over (docs/causal.md, "Readings"):

    * ``slots``: one softmax over every analysed slot. The tree holds
      exp((z - max z) / T); slots without a strength hold the mean term of the analysed
      ones (1 before any analysis, i.e. uniform). An old refresh's large z keeps
      dominating after later refreshes.
    * ``refresh``: one softmax per refresh, over the live slots that refresh analysed,
      scaled to the group's size, so every group (and every unanalysed slot) has mean
      weight 1: a refresh reweights only among its own slots, and no earlier refresh
      outweighs a later one.
    """

    def __init__(self, capacity: int, temperature: float, signed: bool, scope: str = "slots") -> None:
        if scope not in WEIGHT_SCOPES:
            raise ValueError(f"buffer.weight_scope: must be one of {WEIGHT_SCOPES}, got {scope!r}")
        self.tree = SumTree(capacity)
        self.temperature = temperature
        self.signed = signed
        self.scope = scope
        self.strength = np.full(capacity, np.nan, dtype=np.float64)
        # which refresh gave each slot its strength (-1: none); read by scope=refresh only
        self.origin = np.full(capacity, -1, dtype=np.int64)
        self.fill = 1.0
        self.n_refreshes = 0

    def on_add(self, index: int) -> None:
        self.strength[index] = np.nan
        self.origin[index] = -1
        self.tree.set_one(index, self.fill)

    def refresh(self, indices: np.ndarray, strengths: np.ndarray, size: int) -> None:
        s = np.asarray(strengths, dtype=np.float64)
        if s.shape != indices.shape:
            raise ValueError(f"strength provider returned {s.shape} values for {indices.shape} transitions")
        if not np.all(np.isfinite(s)):
            raise ValueError("strength provider returned non-finite strengths")
        self.strength[indices] = s if self.signed else np.abs(s)
        self.origin[indices] = self.n_refreshes
        self.n_refreshes += 1
        self._recompute(size)

    def _recompute(self, size: int) -> None:
        if self.scope == "refresh":
            self.tree.rebuild(self._refresh_scoped_leaves(size))
            return
        leaves = np.zeros(self.tree.capacity)
        tau = self.strength[:size]
        known = np.isfinite(tau)
        if known.any():
            x = tau[known] / self.temperature
            terms = np.exp(x - x.max())
            leaves[:size][known] = terms
            self.fill = float(terms.mean())
        else:
            self.fill = 1.0
        leaves[:size][~known] = self.fill
        self.tree.rebuild(leaves)

    def _refresh_scoped_leaves(self, size: int) -> np.ndarray:
        """n_g * softmax_g(z / T) within each refresh g's live slots; 1 elsewhere."""
        leaves = np.zeros(self.tree.capacity)
        leaves[:size] = 1.0
        origin = self.origin[:size]
        for g in np.unique(origin[origin >= 0]):
            members = np.flatnonzero(origin == g)
            x = self.strength[members] / self.temperature
            terms = np.exp(x - x.max())
            leaves[members] = terms * (len(members) / terms.sum())
        self.fill = 1.0
        return leaves

    def probs(self, indices: np.ndarray) -> np.ndarray:
        return self.tree.get(indices) / self.tree.total

    def stats(self, size: int) -> dict[str, float]:
        leaves = self.tree.leaves[:size]
        p = leaves / leaves.sum()
        nz = p[p > 0]
        entropy = float(-(nz * np.log(nz)).sum())
        return {
            "causal_weight_entropy": entropy / math.log(size) if size > 1 else 1.0,
            # effective sample size exp(H) of the causal distribution, as a fraction of the pool
            "causal_ess": math.exp(entropy) / size if size > 0 else 1.0,
            "causal_fraction": float(np.isfinite(self.strength[:size]).mean()),
            "causal_refreshes": float(self.n_refreshes),
        }

    def state_dict(self) -> dict:
        import torch

        state = {"strength": torch.from_numpy(self.strength.copy()), "fill": self.fill,
                 "leaves": torch.from_numpy(self.tree.leaves.copy()), "n_refreshes": self.n_refreshes}
        if self.scope != "slots":  # today's checkpoints stay as they were
            state["origin"] = torch.from_numpy(self.origin.copy())
        return state

    def load_state_dict(self, state: dict) -> None:
        self.strength[:] = state["strength"].numpy()
        self.fill = float(state["fill"])
        self.tree.rebuild(state["leaves"].numpy())
        self.n_refreshes = int(state["n_refreshes"])
        if self.scope != "slots":
            self.origin[:] = state["origin"].numpy()


class WarmupWeights(CausalWeights):
    """The known-harm positive control (``buffer.strengths=warmup``, docs/results-dose.md):
    the causal half of the mixture is uniform over the first ``n_warmup`` transitions ever
    stored (the random-action warm-up, ``env.learning_starts``) and zero elsewhere.

    No causal analysis runs; the weights are fixed from the first add on. Its harm is
    expected before any run: a share mu of every batch is drawn from a few thousand
    random-policy transitions that never change, so the critic sees less of the data the
    current policy produces. It is a control of the protocol's sensitivity, never a
    reading of the paper."""

    def __init__(self, capacity: int, n_warmup: int) -> None:
        if n_warmup < 1:
            raise ValueError(f"the warm-up control needs at least one warm-up transition, got {n_warmup} "
                             "(env.learning_starts)")
        super().__init__(capacity, temperature=1.0, signed=False)
        self.n_warmup = int(n_warmup)
        self.n_seen = 0
        self.fill = 0.0

    def on_add(self, index: int) -> None:
        warm = self.n_seen < self.n_warmup
        self.n_seen += 1
        # strength 0 marks a weighted slot (causal_fraction counts them); NaN the rest
        self.strength[index] = 0.0 if warm else np.nan
        self.origin[index] = -1
        self.tree.set_one(index, 1.0 if warm else 0.0)

    def refresh(self, indices: np.ndarray, strengths: np.ndarray, size: int) -> None:
        raise RuntimeError("the warm-up control has fixed weights: it takes no causal refresh")

    def state_dict(self) -> dict:
        return {**super().state_dict(), "n_seen": self.n_seen}

    def load_state_dict(self, state: dict) -> None:
        super().load_state_dict(state)
        self.n_seen = int(state["n_seen"])


def total_variation(p: np.ndarray, q: np.ndarray) -> float:
    """TV(p, q) = 1/2 sum |p_i - q_i| of two distributions over the same slots."""
    return 0.5 * float(np.abs(p - q).sum())


class _CausalMixture:
    """Shared machinery of ERCI and PERCI: causal weights, curriculum mu, IS exponent beta,
    temporary buffer."""

    name = "causal"

    def __init__(self, capacity: int, provider: StrengthProvider | None, eta: float, temperature: float,
                 temp_capacity: int, signed: bool, beta_start: float, beta_end: float,
                 weight_scope: str = "slots", temp_start: int = 0, stratified: bool = True,
                 warmup_weights: int | None = None) -> None:
        if temp_start < 0:
            raise ValueError(f"temp_start must be >= 0, got {temp_start}")
        if (provider is None) == (warmup_weights is None):
            raise ValueError("a causal sampler (buffer=erci|perci) takes either a causal-strength provider or, "
                             "for the warm-up control (buffer.strengths=warmup), warmup_weights: exactly one")
        self.causal: CausalWeights = (CausalWeights(capacity, temperature, signed, weight_scope)
                                      if warmup_weights is None else WarmupWeights(capacity, warmup_weights))
        self.temp = TemporaryIndexBuffer(temp_capacity)
        self.provider = provider
        self.eta = eta
        self.mu = eta
        self.beta_start, self.beta_end, self.beta = beta_start, beta_end, beta_start
        self.failed_refreshes = 0
        # The first temp_start transitions (the random warm-up when buffer.analyse_warmup is
        # false) never enter the temporary buffer, so no analysis sees them.
        self.temp_start = int(temp_start)
        self.n_added = 0
        # stratified: the causal share of a batch is drawn one per slice of the tree's total
        # (PER's habit); false: i.i.d. draws. Both have the same marginal per element.
        self.stratified = stratified

    @property
    def n_analyses(self) -> int:
        """How many times the provider has been called (successful or not)."""
        return self.causal.n_refreshes + self.failed_refreshes

    def _temp_fills_next(self) -> bool:
        """True when the next add fills the temporary buffer: the provider then reads it."""
        return self.n_added >= self.temp_start and self.temp.count + 1 == self.temp.capacity

    def needs_data_on_add(self) -> bool:
        """True when the next add triggers a causal analysis, which reads the stored data."""
        return self.provider is not None and self._temp_fills_next()

    def _on_add_causal(self, index: int, size: int) -> None:
        self.causal.on_add(index)
        self.n_added += 1
        if self.provider is None:  # the warm-up control: fixed weights, no analysis
            return
        if self.n_added > self.temp_start and self.temp.push(index):
            indices = self.temp.drain()
            strengths = self.provider(indices)
            if strengths is None:
                self.failed_refreshes += 1
            else:
                self.causal.refresh(indices, strengths, size)
                # the refresh's record keeps the dose its weights give (docs/results-dose.md)
                note = getattr(self.provider, "record_dose", None)
                if note is not None:
                    note(self.dose(size))

    def base_probs(self, size: int) -> np.ndarray:
        """q: the base sampler's distribution over the live slots (uniform for ERCI)."""
        return np.full(size, 1.0 / size)

    def causal_probs(self, size: int) -> np.ndarray:
        """w: the causal weights as a distribution over the live slots."""
        return self.causal.tree.leaves[:size] / self.causal.tree.total

    def _mix(self, q: np.ndarray, w: np.ndarray, size: int) -> np.ndarray:
        """p from its parts, (1 - mu) q + mu w (PERCI's dilute mix has a tree of its own)."""
        return (1.0 - self.mu) * q + self.mu * w

    def sampling_probs(self, size: int) -> np.ndarray:
        """p: the distribution the batch elements are drawn from, over the live slots."""
        return self._mix(self.base_probs(size), self.causal_probs(size), size)

    def dose(self, size: int) -> dict[str, float]:
        """How far the causal part moves the batch off the base sampler q.

        ``causal_tv`` is TV(w, q) of the causal weights w; ``redirected_share`` is TV(p, q)
        of the sampling distribution p, the share of draws that go elsewhere than q would
        send them (mu * TV(w, q) for a mixture p = (1 - mu) q + mu w)."""
        if size < 1 or self.causal.tree.total <= 0:
            return {"causal_tv": 0.0, "redirected_share": 0.0}
        q, w = self.base_probs(size), self.causal_probs(size)
        return {"causal_tv": total_variation(w, q), "redirected_share": total_variation(self._mix(q, w, size), q)}

    def _mixture_indices(self, base: Callable[[int], np.ndarray], batch_size: int,
                         rng: np.random.Generator) -> np.ndarray:
        from_causal = rng.random(batch_size) < self.mu
        idx = np.empty(batch_size, dtype=np.int64)
        k = int(from_causal.sum())
        if k:
            idx[from_causal] = self.causal.tree.sample(k, rng, self.stratified)
        if k < batch_size:
            idx[~from_causal] = base(batch_size - k)
        return idx

    def set_progress(self, episode: int, max_episodes: int) -> None:
        self.mu = curriculum_mu(self.eta, episode, max_episodes)
        self.beta = linear_schedule(self.beta_start, self.beta_end, episode, max_episodes)

    def _stats(self, size: int) -> dict[str, float]:
        return {"mu": self.mu, **self.causal.stats(size), "failed_refreshes": float(self.failed_refreshes),
                **self.dose(size)}

    def _state(self) -> dict:
        import torch

        state = {"causal": self.causal.state_dict(), "mu": self.mu, "beta": self.beta,
                 "failed": self.failed_refreshes,
                 "temp_indices": torch.from_numpy(self.temp.indices[:self.temp.count].copy())}
        if self.temp_start:  # today's checkpoints stay as they were
            state["n_added"] = self.n_added
        return state

    def _load(self, state: dict) -> None:
        self.causal.load_state_dict(state["causal"])
        self.mu = float(state["mu"])
        self.beta = float(state["beta"])
        self.failed_refreshes = int(state["failed"])
        t = state["temp_indices"].numpy()
        self.temp.count = len(t)
        self.temp.indices[:len(t)] = t
        if self.temp_start:
            if "n_added" not in state:
                raise ValueError("the checkpoint has no add count, so the analysed warm-up cannot be "
                                 "skipped on resume (it was written with buffer.analyse_warmup=true)")
            self.n_added = int(state["n_added"])


class ERCISampler(_CausalMixture):
    """ERCI: p_i = (1 - mu) / N + mu * w_i (paper Eq. 6 curriculum); IS correction optional."""

    name = "erci"

    def __init__(self, capacity: int, provider: StrengthProvider | None, eta: float, temperature: float,
                 temp_capacity: int, signed: bool = False, importance_sampling: bool = False,
                 beta_start: float = 0.4, beta_end: float = 1.0, weight_scope: str = "slots",
                 temp_start: int = 0, stratified: bool = True, warmup_weights: int | None = None) -> None:
        super().__init__(capacity, provider, eta, temperature, temp_capacity, signed, beta_start, beta_end,
                         weight_scope, temp_start, stratified, warmup_weights)
        self.importance_sampling = importance_sampling

    def on_add(self, index: int, size: int) -> None:
        self._on_add_causal(index, size)

    def probs(self, indices: np.ndarray, size: int) -> np.ndarray:
        return (1.0 - self.mu) / size + self.mu * self.causal.probs(indices)

    def sample(self, batch_size: int, size: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        idx = self._mixture_indices(lambda n: rng.integers(0, size, n), batch_size, rng)
        if not self.importance_sampling:
            return idx, np.ones(batch_size, dtype=np.float32)
        return idx, importance_weights(self.probs(idx, size), size, self.beta)

    def update_priorities(self, indices: np.ndarray, td_abs: np.ndarray) -> None:
        pass

    def stats(self, size: int) -> dict[str, float]:
        return self._stats(size)

    def state_dict(self) -> dict:
        return self._state()

    def load_state_dict(self, state: dict) -> None:
        self._load(state)


class PERCISampler(_CausalMixture):
    """PERCI, two readings of the paper's RQ3 (``mix``, docs/causal.md "Readings"):

    * ``share``: p_i = (1 - mu) * p_td_i / sum(p_td) + mu * w_i, each part a distribution,
      drawn from its own tree (the causal part has the share mu, as in ERCI);
    * ``dilute``: one tree whose leaves are (1 - mu) * p_td_i + mu * w_i / max(w), the
      causal weights normalised to a largest weight of 1 and added to the unnormalised TD
      priority at the same position; the causal part's share of the draws is then
      mu * sum(w / max w) over the whole leaf total, not mu.

    IS weights from p_i in both.
    """

    name = "perci"

    def __init__(self, capacity: int, provider: StrengthProvider | None, eta: float, temperature: float,
                 temp_capacity: int, alpha: float, beta_start: float, beta_end: float, eps: float,
                 signed: bool = False, weight_scope: str = "slots", temp_start: int = 0,
                 stratified: bool = True, mix: str = "share", warmup_weights: int | None = None) -> None:
        if mix not in PERCI_MIXES:
            raise ValueError(f"buffer.perci_mix: must be one of {PERCI_MIXES}, got {mix!r}")
        super().__init__(capacity, provider, eta, temperature, temp_capacity, signed, beta_start, beta_end,
                         weight_scope, temp_start, stratified, warmup_weights)
        self.td = TDPriorities(capacity, alpha, eps)
        self.mix = mix
        # dilute: the combined leaves, rewritten whenever a TD priority, a causal weight or mu
        # changes; w_max is the largest causal leaf at the last rewrite of every leaf
        self.combined = SumTree(capacity) if mix == "dilute" else None
        self.w_max = 1.0
        self._size = 0

    def _combined_values(self, td: np.ndarray, causal: np.ndarray) -> np.ndarray:
        return (1.0 - self.mu) * td + self.mu * (causal / self.w_max)

    def _rewrite_combined(self) -> None:
        assert self.combined is not None
        causal = self.causal.tree.leaves
        live = causal[:self._size]
        self.w_max = float(live.max()) if live.size and live.max() > 0 else 1.0
        self.combined.rebuild(self._combined_values(self.td.tree.leaves, causal))

    def on_add(self, index: int, size: int) -> None:
        self.td.on_add(index)
        refreshes = self.n_analyses
        self._on_add_causal(index, size)
        if self.combined is None:
            return
        self._size = size
        if self.n_analyses != refreshes:  # a refresh rewrote the causal leaves
            self._rewrite_combined()
        else:
            value = self._combined_values(self.td.tree.get([index]), self.causal.tree.get([index]))
            self.combined.set_one(index, float(value[0]))

    def base_probs(self, size: int) -> np.ndarray:
        return self.td.tree.leaves[:size] / self.td.tree.total

    def _mix(self, q: np.ndarray, w: np.ndarray, size: int) -> np.ndarray:
        if self.combined is not None:
            return self.combined.leaves[:size] / self.combined.total
        return super()._mix(q, w, size)

    def probs(self, indices: np.ndarray, size: int) -> np.ndarray:
        if self.combined is not None:
            return self.combined.get(indices) / self.combined.total
        return (1.0 - self.mu) * self.td.probs(indices) + self.mu * self.causal.probs(indices)

    def sample(self, batch_size: int, size: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        if self.combined is not None:
            idx = self.combined.sample(batch_size, rng, self.stratified)
        else:
            idx = self._mixture_indices(lambda n: self.td.tree.sample(n, rng), batch_size, rng)
        return idx, importance_weights(self.probs(idx, size), size, self.beta)

    def update_priorities(self, indices: np.ndarray, td_abs: np.ndarray) -> None:
        self.td.update(indices, td_abs)
        if self.combined is not None:
            idx = np.asarray(indices, dtype=np.int64)
            self.combined.set(idx, self._combined_values(self.td.tree.get(idx), self.causal.tree.get(idx)))

    def set_progress(self, episode: int, max_episodes: int) -> None:
        mu = self.mu
        super().set_progress(episode, max_episodes)
        if self.combined is not None and self.mu != mu:
            self._rewrite_combined()

    def causal_share(self) -> float:
        """The fraction of draws that the causal part accounts for (mu under ``share``)."""
        if self.combined is None:
            return self.mu
        total = self.combined.total
        return self.mu * float(self.causal.tree.leaves.sum()) / self.w_max / total if total > 0 else 0.0

    def stats(self, size: int) -> dict[str, float]:
        out = {**self._stats(size), "beta": self.beta, "mean_priority": self.td.tree.total / max(size, 1)}
        if self.combined is not None:
            out["causal_share"] = self.causal_share()
        return out

    def state_dict(self) -> dict:
        state = {**self._state(), "td": self.td.state_dict()}
        if self.combined is not None:
            import torch

            state["combined"] = {"leaves": torch.from_numpy(self.combined.leaves.copy()),
                                 "w_max": self.w_max, "size": self._size}
        return state

    def load_state_dict(self, state: dict) -> None:
        self._load(state)
        self.td.load_state_dict(state["td"])
        if self.combined is not None:
            self.combined.rebuild(state["combined"]["leaves"].numpy())
            self.w_max = float(state["combined"]["w_max"])
            self._size = int(state["combined"]["size"])
