"""The paper's dueling deep Q-network (Wang & Jin 2024, §4), its layer names and transfer levels.

The network reads the 84 x 84 RGB game window (§3.2.1) and returns one Q-value per action of
Table 1. Its six layers carry fixed names (``LAYERS``); a transfer level ("1" ... "4", "4+2fc",
§3.3 and §5) is the tuple of layer names it copies from the base network, so "n conv" and
"4 conv + 2 fc" mean one thing everywhere (``TRANSFER_LEVELS``).

Spatial sizes through the convolution stack (no padding): 84 -> 20 -> 9 -> 7 -> 1, so conv4's
output is 1 x 1 x 200 and 84 is the only input side that makes the paper's 7 x 7 conv4 end there.

Speed: the whole module runs in channels-last memory format (NHWC strides on NCHW tensors),
which makes a batch-32 training step on one CPU core about 30 % cheaper than NCHW
(docs/guide/decisions.md#the-machines; ``benchmarks/variants.py`` measures it). The environment
already yields NHWC frames, so converting them is a free stride permutation.

The ``template`` reading's network (``TemplateQNetwork``, ``DQNConfig.network``) is the same
trunk without biases and a dueling head that reads conv4's two halves, as the Double-Dueling-DQN
tutorial the paper's network matches builds it; ``network_class`` names the class of each.

bf16 (``DQNConfig.precision``) runs these networks on bf16 copies of their weights:
``shipcolav.agent.bf16``. Nothing here changes for it.
"""

from __future__ import annotations

import torch
from torch import nn

from shipcolav.architecture import LAYERS, N_ACTIONS, NETWORKS, OBS_SHAPE, TRANSFER_LEVELS

CONV_FEATURES = 200
"""conv4's 200 filters on a 1 x 1 map: the flattened feature vector the dueling head reads."""

_MODULE_PATHS = {
    "conv1": "conv_trunk.conv1",
    "conv2": "conv_trunk.conv2",
    "conv3": "conv_trunk.conv3",
    "conv4": "conv_trunk.conv4",
    "fc_value": "fc_value",
    "fc_advantage": "fc_advantage",
}


def _init_like_keras(module: nn.Module) -> None:
    """Glorot-uniform weights, zero biases: TensorFlow 2's defaults for Conv2D and Dense.

    §3.3 says the layers that are not transferred are "uniformly initialized" and §4 that the
    network was built with TensorFlow 2, whose default initialiser is Glorot uniform; we follow it
    rather than PyTorch's own (Kaiming-uniform) default.
    """
    for layer in module.modules():
        if isinstance(layer, (nn.Conv2d, nn.Linear)):
            nn.init.xavier_uniform_(layer.weight)
            if layer.bias is not None:  # the template network's layers have none
                nn.init.zeros_(layer.bias)


class ConvTrunk(nn.Module):
    """The four convolution layers of §4 and the flatten: the feature extractor of §3.3.

    Input: float images in [0, 1], shape (batch, 3, 84, 84) (NCHW, any memory format).
    Output: (batch, 200). Usable on its own, e.g. as a Stable-Baselines3 features extractor.
    ``bias=False``: convolutions without biases (the template network's).
    """

    def __init__(self, in_channels: int = OBS_SHAPE[2], bias: bool = True) -> None:
        super().__init__()
        self.conv1 = nn.Conv2d(in_channels, 32, kernel_size=8, stride=4, bias=bias)
        self.conv2 = nn.Conv2d(32, 64, kernel_size=4, stride=2, bias=bias)
        self.conv3 = nn.Conv2d(64, 64, kernel_size=3, stride=1, bias=bias)
        self.conv4 = nn.Conv2d(64, CONV_FEATURES, kernel_size=7, stride=1, bias=bias)
        self.relu = nn.ReLU()
        _init_like_keras(self)

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        x = self.relu(self.conv1(images))
        x = self.relu(self.conv2(x))
        x = self.relu(self.conv3(x))
        x = self.relu(self.conv4(x))
        return torch.flatten(x, start_dim=1)


def to_network_input(obs: torch.Tensor) -> torch.Tensor:
    """uint8 frames (batch, 84, 84, 3) as the env yields them -> float (batch, 3, 84, 84) in [0, 1].

    ``permute`` of an NHWC-contiguous tensor is already channels-last NCHW, so the conversion keeps
    the pixels where they are; dividing the fresh copy in place saves a second 2.7 MB pass at
    batch 32.
    """
    images = obs.permute(0, 3, 1, 2).to(torch.float32, copy=True).div_(255.0)
    return images.contiguous(memory_format=torch.channels_last)


class QNetwork(nn.Module):
    """Dueling deep Q-network of Wang & Jin (2024), §4 (after Wang et al. 2016, dueling DQN).

    "The first convolutional layer convolves 32 8x8 filters with stride 4. The second [...] 64
    4x4 filters with stride 2. The third [...] 64 3x3 filters with stride 1. The fourth [...] 200
    7x7 filters with stride 1. The following fully connected layers are designed with a dueling
    structure." (§4). ReLU follows every convolution. The "two fully connected layers" of §3.3
    are the value stream ``fc_value`` (200 -> 1) and the advantage stream ``fc_advantage``
    (200 -> 7), combined as Q = V + A - mean(A).

    Input: uint8 frames (batch, 84, 84, 3), NHWC as the environment yields them.
    Output: Q-values (batch, 7), one per action of Table 1.
    """

    kind = "paper"
    """Its ``DQNConfig.network`` (``architecture.NETWORKS``)."""

    def __init__(self) -> None:
        super().__init__()
        self._build_layers()
        self.to(memory_format=torch.channels_last)

    def _build_layers(self) -> None:
        self.conv_trunk = ConvTrunk()
        self.fc_value = nn.Linear(CONV_FEATURES, 1)
        self.fc_advantage = nn.Linear(CONV_FEATURES, N_ACTIONS)
        _init_like_keras(self)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        features = self.conv_trunk(to_network_input(obs))
        value = self.fc_value(features)
        advantage = self.fc_advantage(features)
        # Subtracting the mean advantage makes V and A identifiable (Wang et al. 2016, Eq. 9).
        return value + advantage - advantage.mean(dim=1, keepdim=True)


TEMPLATE_HALF = CONV_FEATURES // 2
"""The template network's conv4 halves: 100 features feed the advantage stream, 100 the value."""


class TemplateQNetwork(QNetwork):
    """The ``template`` reading's network: the Double-Dueling-DQN tutorial's Qnetwork
    (A. Juliani, ``awjuliani/DeepRL-Agents``, ``Double-Dueling-DQN.ipynb``) with h = 200.

    The notebook builds conv1 ... conv4 with ``slim.conv2d(..., biases_initializer=None)``: no
    biases, ReLU after each, Glorot-uniform weights (slim's default), the paper's sizes. Its
    dueling head is ``streamAC, streamVC = tf.split(conv4, 2, 3)``: the *first* half of conv4's
    channels (0 ... 99 here) feeds the advantage stream, the *second* (100 ... 199) the value
    stream, each through one bias-free linear layer whose weights start ``xavier_init``
    (Glorot uniform; the notebook's later revision, 8e72b7e: its first used ``tf.random_normal``):
    ``AW`` (100 x 7) is ``fc_advantage``, ``VW`` (100 x 1) is ``fc_value``. Q = V +
    (A - mean_a A), as the paper's. Same layer names as ``QNetwork``, so every transfer level
    selects the same layers; its checkpoints fit only a template network
    (``checkpoint.load_checkpoint``).
    """

    kind = "template"

    def _build_layers(self) -> None:
        self.conv_trunk = ConvTrunk(bias=False)  # Glorot uniform, as slim.conv2d's default
        self.fc_value = nn.Linear(TEMPLATE_HALF, 1, bias=False)
        self.fc_advantage = nn.Linear(TEMPLATE_HALF, N_ACTIONS, bias=False)
        with torch.no_grad():  # AW then VW, the notebook's order
            nn.init.xavier_uniform_(self.fc_advantage.weight)
            nn.init.xavier_uniform_(self.fc_value.weight)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        features = self.conv_trunk(to_network_input(obs))
        advantage = self.fc_advantage(features[:, :TEMPLATE_HALF])
        value = self.fc_value(features[:, TEMPLATE_HALF:])
        return value + advantage - advantage.mean(dim=1, keepdim=True)


NETWORK_CLASSES: dict[str, type[QNetwork]] = {"paper": QNetwork, "template": TemplateQNetwork}


def network_class(kind: str) -> type[QNetwork]:
    """The class of ``DQNConfig.network`` ``kind``; a ValueError naming the known ones."""
    if kind not in NETWORK_CLASSES:
        raise ValueError(f"unknown network {kind!r}; expected one of {NETWORKS}")
    return NETWORK_CLASSES[kind]


def layer_module(net: QNetwork, layer: str) -> nn.Module:
    """The module of one named layer (one of ``LAYERS``)."""
    if layer not in _MODULE_PATHS:
        raise ValueError(f"unknown layer {layer!r}; expected one of {LAYERS}")
    return net.get_submodule(_MODULE_PATHS[layer])


def layer_parameters(net: QNetwork, level: str) -> list[str]:
    """Names (as in ``net.state_dict()``) of the parameters that transfer level ``level`` selects.

    Args:
        net: the network whose parameter names are listed.
        level: a key of ``TRANSFER_LEVELS`` ("1", "2", "3", "4" or "4+2fc").

    Returns:
        Parameter names in network order, e.g. level "1" ->
        ``["conv_trunk.conv1.weight", "conv_trunk.conv1.bias"]``.
    """
    if level not in TRANSFER_LEVELS:
        raise ValueError(
            f"unknown transfer level {level!r}; expected one of {tuple(TRANSFER_LEVELS)}"
        )
    prefixes = tuple(_MODULE_PATHS[layer] + "." for layer in TRANSFER_LEVELS[level])
    return [name for name, _ in net.named_parameters() if name.startswith(prefixes)]
