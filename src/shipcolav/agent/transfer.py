"""Layer-level transfer from the base network: baseline, finetuning, feature extraction (§3.3).

Wang & Jin (2024), §3.3 and Fig. 3: the target network is freshly initialised, then the first
layers (the transfer level, ``shipcolav.architecture.TRANSFER_LEVELS``) are overwritten
with the base network's. With *finetuning* the copied layers keep training; with *feature
extraction* they are frozen ("a fixed feature extractor") and only the rest is trained. The
*baseline* copies nothing.

Frozen means: ``requires_grad`` is False, so autograd computes no gradient for them (nor, when
they come first, for anything before them), and ``trainable_parameters`` leaves them out of the
optimiser: no update, no weight decay, no Adam moments. Feature extraction with "4+2fc" would
freeze every layer and is refused (§5 uses "4 conv + 2 fc" with finetuning only).

The base network comes from a checkpoint (``shipcolav.agent.checkpoint``), read with the
configuration hash the transfer expects, so a base network trained under another simulator or
configuration is refused rather than silently reused; a run hands over the one it has read
already (``checkpoint.BaseNetwork``), so nothing reads it twice.
"""

from __future__ import annotations

import os

import torch
from torch import nn

from shipcolav.agent.checkpoint import BaseNetwork, load_checkpoint
from shipcolav.agent.network import QNetwork, layer_parameters, network_class
from shipcolav.runs.run_config import check_method_level


def build_network(
    method: str, level: str | None, checkpoint_path: str | os.PathLike | None,
    expected_config_hash: str | None, seed: int, network: str = "paper", *,
    base: BaseNetwork | None = None,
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
        network: ``DQNConfig.network``: the class built (``network.network_class``); the base
            checkpoint must hold the same network.
        base: the base network as ``checkpoint.prepare_run`` read it: its layers are copied and
            ``checkpoint_path`` is not read again.

    Raises:
        ValueError: an invalid method/level combination, or an unknown network (naming it).
        CheckpointError: an unusable checkpoint, or one holding another network (see
            ``checkpoint.load_checkpoint``).
    """
    level = check_method_level(method, level, checkpoint_path)
    architecture = network_class(network)
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        net = architecture()
    if method == "baseline":
        return net
    if base is None:
        base_state = load_checkpoint(checkpoint_path, expected_config_hash, network)["state_dict"]
    else:
        base_state = base.state_dict
    params = dict(net.named_parameters())
    with torch.no_grad():
        for name in layer_parameters(net, level):
            params[name].copy_(base_state[name])  # copy_ keeps the channels-last format
            if method == "feature_extraction":
                params[name].requires_grad_(False)
    return net


def trainable_parameters(net: nn.Module) -> list[nn.Parameter]:
    """The parameters an optimiser should see: those not frozen by feature extraction."""
    return [p for p in net.parameters() if p.requires_grad]


def frozen_parameter_names(net: nn.Module) -> list[str]:
    """Names of the frozen parameters (empty for the baseline and finetuning)."""
    return [name for name, p in net.named_parameters() if not p.requires_grad]
