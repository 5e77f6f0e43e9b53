"""The names the whole study is keyed by, without torch: layers, transfer levels, methods, and
what the figures, tables and claims call them.

The network's six layers (§4) carry fixed names, and a transfer level ("1" ... "4" conv, "4+2fc",
§3.3 and §5) is the tuple of layer names it copies from the base network, so "n conv" and
"4 conv + 2 fc" mean one thing in the code, the run directories and the figures. The network
(``shipcolav.agent.network``), the transfer (``shipcolav.agent.transfer``), the grid and the figure
scripts all read them from here; the cases are ``shipcolav.sim.cases``.

A configuration is a (method, level) pair of ``CONFIGURATIONS``; its words are the legends of
Figs. 7-8 (``METHOD_LABELS``, ``LEVEL_LABELS``, ``label``) and, for what it does to each layer, of
Fig. 3 (``ROLES``, ``layer_roles``). They sit with the names rather than beside the figures
because the registered claims (``shipcolav.analysis.paper_claims``), a floor below the figures,
are worded with them. Every layer above ``sim/`` may import this module; it imports only
``sim.config``.
"""

from __future__ import annotations

from shipcolav.sim import config

N_ACTIONS: int = len(config.ACTIONS_DEG)
"""Table 1's actions: the network's outputs and the environment's ``Discrete`` action space."""

OBS_SHAPE: tuple[int, int, int] = (config.OBS_SIZE, config.OBS_SIZE, 3)
"""One observation: height, width, RGB channels, uint8 (§3.2.1,
docs/guide/decisions.md#observation): the network's input, as the environment draws it and the
replay stores it."""

LAYERS: tuple[str, ...] = ("conv1", "conv2", "conv3", "conv4", "fc_value", "fc_advantage")
"""The six layers of §4, input to output; the names used in every checkpoint and transfer."""

TRANSFER_LEVELS: dict[str, tuple[str, ...]] = {
    "1": LAYERS[:1],
    "2": LAYERS[:2],
    "3": LAYERS[:3],
    "4": LAYERS[:4],
    "4+2fc": LAYERS,
}
"""Transfer level (the legend of Figs. 7-8: "1 conv" ... "4 conv", "4 conv + 2 fc") -> the layers
copied from the base network. §3.3: level n copies "the former n convolution layers closer to the
input"; "4+2fc" is the whole network (§5)."""

NETWORKS: tuple[str, ...] = ("paper", "template")
"""``DQNConfig.network``: the network of §4 as the reference builds it (``network.QNetwork``), or
the Double-Dueling-DQN tutorial's network it matches layer for layer (``network.TemplateQNetwork``,
the ``template`` reading): the same six layer names, so the transfer levels are the same."""

METHODS: tuple[str, ...] = ("baseline", "finetune", "feature_extraction")
"""Transfer methods of §3.3 and Fig. 3 (and the legend of Figs. 7-8)."""

BASELINE_LEVEL = "0"
"""The level name of the baseline (no layer transferred), as in the run directory."""

METHOD_LEVELS: dict[str, tuple[str, ...]] = {
    "baseline": (BASELINE_LEVEL,),
    "finetune": ("1", "2", "3", "4", "4+2fc"),
    # Feature extraction of the whole network would freeze every layer (§5: "meaningless").
    "feature_extraction": ("1", "2", "3", "4"),
}

CONFIGURATIONS: tuple[tuple[str, str], ...] = tuple(
    (method, level) for method in METHODS for level in METHOD_LEVELS[method]
)
"""The ten (method, level) configurations of every target case
(docs/guide/decisions.md#the-study)."""

METHOD_LABELS = {"baseline": "baseline", "finetune": "finetuning",
                 "feature_extraction": "feature extraction"}
LEVEL_LABELS = {"0": "baseline", "1": "1 conv", "2": "2 conv", "3": "3 conv", "4": "4 conv",
                "4+2fc": "4 conv + 2 fc"}
"""Transfer level (the baseline's "0" included) -> its name in the legends of Figs. 7-8."""

ROLES = ("random", "copied_trained", "copied_frozen")
"""What a configuration does to one layer (Fig. 3): fresh random initialisation; copied from the
base network and trained on (finetuning); copied and frozen (feature extraction)."""


def layer_roles(method: str, level: str) -> dict[str, str]:
    """The role (one of ``ROLES``) of every layer of ``LAYERS`` in one configuration (Fig. 3).

    Args:
        method: one of ``METHODS``.
        level: "0" for the baseline, else a level of ``METHOD_LEVELS[method]``.
    """
    if method not in METHODS or level not in METHOD_LEVELS[method]:
        raise ValueError(f"no configuration ({method!r}, {level!r}); expected one of "
                         f"{CONFIGURATIONS}")
    copied = () if method == "baseline" else TRANSFER_LEVELS[level]
    role = "copied_frozen" if method == "feature_extraction" else "copied_trained"
    return {layer: (role if layer in copied else "random") for layer in LAYERS}


def label(method: str, level: str) -> str:
    """Human name of a configuration: "baseline", "finetuning 3 conv", ..."""
    return "baseline" if method == "baseline" else f"{METHOD_LABELS[method]} {LEVEL_LABELS[level]}"

