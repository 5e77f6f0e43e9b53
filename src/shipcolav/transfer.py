"""Layer-level transfer from the base network: baseline, finetuning, feature extraction (§3.3).

Wang & Jin (2024), §3.3 and Fig. 3: the target network is freshly initialised, then the first
layers (the transfer level, ``shipcolav.network.TRANSFER_LEVELS``) are overwritten with the base
network's. With *finetuning* the copied layers keep training; with *feature extraction* they are
frozen ("a fixed feature extractor") and only the rest is trained. The *baseline* copies nothing.

Frozen means: ``requires_grad`` is False, so autograd computes no gradient for them (nor, when
they come first, for anything before them), and ``trainable_parameters`` leaves them out of the
optimiser: no update, no weight decay, no Adam moments. Feature extraction with "4+2fc" would
freeze every layer and is refused (§5 uses "4 conv + 2 fc" with finetuning only).

Checkpoints (format ``shipcolav-qnet-v1``, see ``shipcolav.results``) carry the hash of the
configuration that trained them; a transfer names the hash it expects, so a base network trained
under another simulator or configuration is refused rather than silently reused.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import torch
from torch import nn

from shipcolav.architecture import BASELINE_LEVEL, METHODS, TRANSFER_LEVELS
from shipcolav.network import QNetwork, layer_parameters
from shipcolav.results import CHECKPOINT_FORMAT


class CheckpointError(ValueError):
    """A checkpoint that cannot serve as a base network: unreadable, foreign or stale."""


def check_method_level(method: str, level: str | None, checkpoint_path: object = None) -> str:
    """Validate a (method, level) pair and return the level's canonical name.

    Args:
        method: one of ``METHODS``.
        level: a key of ``TRANSFER_LEVELS``, or None / "0" for the baseline.
        checkpoint_path: the base checkpoint; required by the transfer methods, refused by the
            baseline.

    Returns:
        "0" for the baseline, else ``level``.

    Raises:
        ValueError: naming the offending value.
    """
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; expected one of {METHODS}")
    if method == "baseline":
        if level not in (None, BASELINE_LEVEL):
            raise ValueError(
                f"the baseline transfers no layers: level must be {BASELINE_LEVEL!r} or None, "
                f"got {level!r}"
            )
        if checkpoint_path is not None:
            raise ValueError(
                f"the baseline starts from random weights; got checkpoint {checkpoint_path}"
            )
        return BASELINE_LEVEL
    if level not in TRANSFER_LEVELS:
        raise ValueError(
            f"unknown transfer level {level!r} for {method}; expected one of "
            f"{tuple(TRANSFER_LEVELS)}"
        )
    if method == "feature_extraction" and level == "4+2fc":
        raise ValueError(
            "feature_extraction with level '4+2fc' would freeze every layer, leaving nothing to "
            "train (paper §5 uses '4 conv + 2 fc' with finetuning only)"
        )
    if checkpoint_path is None:
        raise ValueError(f"{method} needs a base checkpoint to transfer from")
    return level


def load_checkpoint(
    path: str | os.PathLike, expected_config_hash: str | None = None
) -> dict[str, Any]:
    """Read and check a ``shipcolav-qnet-v1`` checkpoint.

    Args:
        path: the ``model.pt`` file.
        expected_config_hash: the configuration hash the checkpoint must carry; None skips the
            check.

    Returns:
        The checkpoint dict (``format``, ``state_dict``, ``config``, ``config_hash``).

    Raises:
        CheckpointError: the file is missing, truncated or not a shipcolav checkpoint, holds
            another architecture (names which parameters differ) or another configuration hash.
    """
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"checkpoint {path} does not exist")
    try:
        # weights_only: a checkpoint is data, never code to run.
        checkpoint = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises RuntimeError, EOFError, UnpicklingError, ...
        raise CheckpointError(
            f"checkpoint {path} is truncated or not a shipcolav checkpoint ({type(exc).__name__})"
        ) from exc
    if not isinstance(checkpoint, dict) or checkpoint.get("format") != CHECKPOINT_FORMAT:
        found = checkpoint.get("format") if isinstance(checkpoint, dict) else type(checkpoint)
        raise CheckpointError(
            f"checkpoint {path} is not a shipcolav checkpoint (format {found!r}, expected "
            f"{CHECKPOINT_FORMAT!r})"
        )
    for key in ("state_dict", "config", "config_hash"):
        if key not in checkpoint:
            raise CheckpointError(f"checkpoint {path} lacks {key!r}")
    _check_architecture(path, checkpoint["state_dict"])
    stored = checkpoint["config_hash"]
    if expected_config_hash is not None and stored != expected_config_hash:
        raise CheckpointError(
            f"checkpoint {path} was trained with configuration hash {stored!r}, expected "
            f"{expected_config_hash!r} (the simulator or the DQN configuration changed since: "
            "retrain the base network)"
        )
    return checkpoint


def _check_architecture(path: Path, state_dict: Any) -> None:
    if not isinstance(state_dict, dict):
        raise CheckpointError(f"checkpoint {path}: state_dict is a {type(state_dict).__name__}")
    reference = {k: tuple(v.shape) for k, v in QNetwork().state_dict().items()}
    stored = {k: tuple(getattr(v, "shape", ())) for k, v in state_dict.items()}
    missing = sorted(reference.keys() - stored.keys())
    unexpected = sorted(stored.keys() - reference.keys())
    reshaped = [
        f"{k} {stored[k]} != {reference[k]}"
        for k in reference.keys() & stored.keys() if stored[k] != reference[k]
    ]
    if missing or unexpected or reshaped:
        details = "; ".join(
            part for part in (
                f"missing {missing}" if missing else "",
                f"unexpected {unexpected}" if unexpected else "",
                f"shapes {sorted(reshaped)}" if reshaped else "",
            ) if part
        )
        raise CheckpointError(f"checkpoint {path} holds another architecture: {details}")


def build_network(
    method: str, level: str | None, checkpoint_path: str | os.PathLike | None,
    expected_config_hash: str | None, seed: int,
) -> QNetwork:
    """A target network for one configuration of Fig. 3.

    Fresh initialisation from ``seed`` (the global torch generator is left untouched), then the
    layers of ``level`` are copied from the base checkpoint; with feature extraction they are
    frozen (``requires_grad=False``).

    Args:
        method: "baseline", "finetune" or "feature_extraction".
        level: transfer level ("1" ... "4", "4+2fc"); None or "0" for the baseline.
        checkpoint_path: base network checkpoint (None for the baseline).
        expected_config_hash: configuration hash the checkpoint must carry (None: not checked).
        seed: seed of the fresh initialisation.

    Raises:
        ValueError: an invalid method/level combination (naming it).
        CheckpointError: an unusable checkpoint (see ``load_checkpoint``).
    """
    level = check_method_level(method, level, checkpoint_path)
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        net = QNetwork()
    if method == "baseline":
        return net
    state_dict = load_checkpoint(checkpoint_path, expected_config_hash)["state_dict"]
    params = dict(net.named_parameters())
    with torch.no_grad():
        for name in layer_parameters(net, level):
            params[name].copy_(state_dict[name])  # copy_ keeps the channels-last format
            if method == "feature_extraction":
                params[name].requires_grad_(False)
    return net


def trainable_parameters(net: nn.Module) -> list[nn.Parameter]:
    """The parameters an optimiser should see: those not frozen by feature extraction."""
    return [p for p in net.parameters() if p.requires_grad]


def frozen_parameter_names(net: nn.Module) -> list[str]:
    """Names of the frozen parameters (empty for the baseline and finetuning)."""
    return [name for name, p in net.named_parameters() if not p.requires_grad]
