"""Atomic, safe-to-load checkpoints of a whole training run.

Written with ``torch.save`` and read with ``torch.load(weights_only=True)``: only
tensors, numbers, strings and containers, no pickled code. RNG states that are not
tensors are stored as JSON strings.
"""

from __future__ import annotations

import json
import logging
import os
import random
from pathlib import Path
from typing import Any

import numpy as np
import torch

FORMAT_VERSION = 1
log = logging.getLogger(__name__)


class CheckpointError(RuntimeError):
    """A checkpoint that cannot be used; the message says which file and why."""


def rng_state(rng: np.random.Generator) -> dict[str, Any]:
    """Every generator a run draws from: numpy's (exploration, sampling), Python's, torch's
    CPU generator and one CUDA generator per visible GPU (TD3's target smoothing noise is
    drawn on the agent's device)."""
    return {
        "numpy": json.dumps(rng.bit_generator.state),
        "python": json.dumps(random.getstate()),
        "torch": torch.get_rng_state(),
        # torch.cuda.get_rng_state_all initialises CUDA; without a GPU there is nothing to save
        "cuda": torch.cuda.get_rng_state_all() if torch.cuda.is_available() else [],
    }


def restore_rng(rng: np.random.Generator, state: dict[str, Any]) -> None:
    """Restore :func:`rng_state`'s generators. CUDA states are restored when the checkpoint
    has one per visible GPU; checkpoints written on a machine without (or before CUDA
    states were saved) restore the others."""
    rng.bit_generator.state = json.loads(state["numpy"])
    version, internal, gauss = json.loads(state["python"])
    random.setstate((version, tuple(internal), gauss))
    torch.set_rng_state(state["torch"])
    cuda = state.get("cuda") or []
    if cuda and torch.cuda.is_available() and len(cuda) == torch.cuda.device_count():
        torch.cuda.set_rng_state_all(cuda)
    elif cuda:
        log.warning("checkpoint has %d CUDA generator states, this machine %d GPUs: CUDA draws are "
                    "not restored, the resumed run will not equal an uninterrupted one",
                    len(cuda), torch.cuda.device_count() if torch.cuda.is_available() else 0)


def save(path: Path, payload: dict[str, Any]) -> None:
    """Write to a temporary file and rename it over the old checkpoint, so a kill in
    the middle of a save leaves the previous checkpoint intact."""
    tmp = path.with_suffix(path.suffix + ".tmp")
    torch.save({"format_version": FORMAT_VERSION, **payload}, tmp)
    with open(tmp, "rb") as f:
        os.fsync(f.fileno())
    os.replace(tmp, path)


def load(path: Path) -> dict[str, Any]:
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises several types for truncated/garbled files
        raise CheckpointError(
            f"checkpoint {path} is corrupt or unreadable ({type(exc).__name__}: {exc}). "
            "Delete it to restart this run from scratch (its episodes.csv is then regenerated)."
        ) from exc
    if not isinstance(state, dict) or state.get("format_version") != FORMAT_VERSION:
        raise CheckpointError(f"checkpoint {path} has an unknown format (expected version {FORMAT_VERSION})")
    return state
