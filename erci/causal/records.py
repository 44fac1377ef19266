"""The schema of a causal record: one JSON line of ``causal_records.jsonl`` per refresh.

Three kinds of record exist, each holding the keys of the kinds before it:

- ``fallback``: the analysis stopped before segmenting (too few episodes, equal returns,
  constant actions, TICC or k-means failed); ``fallback`` says why.
- ``tscfs``: the TSCFs were found, then the analysis fell back (no informative TSCF,
  discovery failed, non-finite strengths) or went on.
- ``ok``: the analysis completed and its strengths became replay weights
  (``fallback`` is null).

:data:`SCHEMA` lists every key with its JSON type, the first kind that has it, and what it
means; docs/causal.md's table of it is generated from here (erci.analysis.snippets) and
tests/test_records.py checks real records of every kind against it.
"""

from __future__ import annotations

from typing import Any, NamedTuple


class Key(NamedTuple):
    type: str  # JSON type(s): int, number, string, null, list, object
    kind: str  # the first record kind that holds it: fallback | tscfs | ok
    meaning: str
    optional: bool = False  # only under some settings (then the meaning says which)


KINDS = ("fallback", "tscfs", "ok")
SCHEMA: dict[str, Key] = {
    "refresh": Key("int", "fallback", "the analysis' number in the run, 0, 1, ... (fallbacks included)"),
    "episode_ids": Key("list", "fallback", "[first, last] episode number of the analysed transitions"),
    "wall_s": Key("number", "fallback", "seconds the analysis took (this machine's; not compared between runs)"),
    "n_episodes": Key("int", "fallback", "episodes in the temporary buffer (a cut one counts)"),
    "n_transitions": Key("int", "fallback", "transitions analysed"),
    "fallback": Key("string|null", "fallback", "why the analysis fell back (the weights stay as they were); "
                    "null when it completed"),
    "timings": Key("object", "fallback", "seconds per stage (ticc_s, dtw_kmeans_s, gfci_s, strengths_s, total_s; "
                   "a fallback has the stages it ran)"),
    "tscfs": Key("list", "tscfs", "per TSCF: name, n_segments, presence_rate (share of episodes), mean_length "
                 "(steps), mean_first_position (0-1 within the episode), centroid (steps x action dims, in sd "
                 "of the refresh's actions)"),
    "segments_per_episode": Key("number", "tscfs", "TICC segments per episode"),
    "excluded_tscfs": Key("list", "tscfs", "TSCFs left out of discovery: present in every episode, in none, or "
                          "(causal.min_presence) too rarely"),
    "min_presence_episodes": Key("int", "tscfs", "the presence floor in episodes (only with causal.min_presence > 0)",
                                 optional=True),
    "aliased_tscfs": Key("object", "tscfs", "TSCF -> [kept TSCF, sign]: present in the same episodes (+1) or the "
                         "complementary ones (-1) as a kept one, which carries it in the graph (absent from a "
                         "no-informative-TSCF fallback written before issue 43)", optional=True),
    "variables": Key("list", "ok", "the graph's variables: the kept TSCFs and the outcome"),
    "outcome": Key("string", "ok", "the outcome variable's name (R, the episode's return)"),
    "pag": Key("list", "ok", "GFCI's PAG: edges {a, b, mark_a, mark_b, text}"),
    "dag": Key("list", "ok", "the resolved DAG: edges {source, target, rule, strength (direct effect)}"),
    "latent": Key("list", "ok", "pairs the PAG marks as confounded (<->)"),
    "dropped_for_cycles": Key("list", "ok", "PAG edges left out so that the resolved graph is acyclic"),
    "total_strength": Key("object", "ok", "TSCF -> tau, its total effect on R along the DAG's directed paths "
                          "(return units)"),
    "paths": Key("object", "ok", "TSCF -> its directed paths to R, each {path, strength}"),
    "n_paths": Key("object", "ok", "TSCF -> number of directed paths to R"),
    "notes": Key("list", "ok", "what the resolution had to decide (in words)"),
    "tscf_strength": Key("object", "ok", "TSCF -> tau for every TSCF (0 without a path to R; an alias shares "
                         "its kept TSCF's)"),
    "outcome_sd": Key("number", "ok", "the standard deviation of the analysed episodes' returns"),
    "strength_scale": Key("string", "ok", "buffer.strength_scale: outcome_sd (z = tau / outcome_sd) or none "
                          "(z = tau)"),
    "strength_source": Key("string", "ok", "buffer.strengths: causal, shuffled (the placebo) or zero (the flat "
                           "control)"),
    "weight_strength": Key("object", "ok", "TSCF -> z, the strength that became its transitions' replay weight "
                           "exp(|z| / T)"),
    "placebo_mapping": Key("object|null", "ok", "the placebo's derangement, TSCF -> the TSCF whose z it took; "
                           "null otherwise"),
    "causal_tv_after_refresh": Key("number", "ok", "TV(w, q) of the causal weights right after this refresh "
                                   "(runs made since issue 40)", optional=True),
    "redirected_share_after_refresh": Key("number", "ok", "mu * TV(w, q): the share of draws moved off the base "
                                          "sampler right after this refresh (runs made since issue 40)",
                                          optional=True),
}
_TYPES = {"int": (int,), "number": (int, float), "string": (str,), "null": (type(None),), "list": (list,),
          "object": (dict,)}


def kind_of(record: dict[str, Any]) -> str:
    """Which kind a record is (module docstring)."""
    if record.get("fallback") is None and "weight_strength" in record:
        return "ok"
    return "tscfs" if "tscfs" in record else "fallback"


def check_record(record: dict[str, Any]) -> list[str]:
    """What is wrong with a record against :data:`SCHEMA`: keys its kind must have and
    lacks, keys no kind has, values of the wrong type. [] for a good record."""
    kind = kind_of(record)
    upto = KINDS[:KINDS.index(kind) + 1]
    problems = []
    for key, spec in SCHEMA.items():
        if spec.kind in upto and not spec.optional and key not in record:
            problems.append(f"{kind} record lacks {key!r}")
    for key, value in record.items():
        spec = SCHEMA.get(key)
        if spec is None:
            problems.append(f"key {key!r} is not in the schema")
            continue
        allowed = tuple(t for name in spec.type.split("|") for t in _TYPES[name])
        if not isinstance(value, allowed) or (isinstance(value, bool) and spec.type != "bool"):
            problems.append(f"{key!r} is a {type(value).__name__}, the schema says {spec.type}")
    return problems
