"""The bf16 engine (``DQNConfig.precision`` "bf16"): the learner's arithmetic on bf16 copies of
the network's weights, laid out for the CPU's bf16 matrix units (oneDNN's AMX / AVX512-BF16).

The fp32 weights stay the master copy: what Adam updates and what model.pt holds. ``Bf16Weights``
keeps bf16 copies of them, refreshed whenever they change, and computes the network's forward pass
on those; ``greedy_action`` and ``td_update`` are the learner's moves (``shipcolav.agent.dqn``)
run through it, and ``prepare_network`` lays out the masters for it. The fp32 path of the learner
never passes through this module, so its numerics are untouched (the golden replay checks them).
"""

from __future__ import annotations

import weakref
from collections.abc import Callable

import torch
import torch.nn.functional as F
from torch import nn

from shipcolav.agent.network import _MODULE_PATHS, TEMPLATE_HALF, QNetwork, TemplateQNetwork
from shipcolav.agent.replay import Batch
from shipcolav.architecture import LAYERS
from shipcolav.runs.run_config import DQNConfig


def bf16_unavailable() -> str | None:
    """Why this machine cannot run ``precision="bf16"``, or None when it can: it needs oneDNN
    and a CPU with bf16 instructions (AMX-BF16 or AVX512-BF16, as torch's cpuinfo reports)."""
    if not torch.backends.mkldnn.is_available():
        return "this torch build has no oneDNN (mkldnn)"
    capabilities = torch.cpu.get_capabilities()
    if not (capabilities.get("amx_bf16") or capabilities.get("avx512_bf16")):
        return (f"this CPU ({capabilities.get('cpu_name') or 'unknown'}) has neither AMX-BF16 "
                "nor AVX512-BF16")
    if not torch.ops.mkldnn._is_mkldnn_bf16_supported():
        return "oneDNN reports no bf16 support on this CPU"
    return None


class Bf16Weights:
    """bf16 copies of a ``QNetwork``'s parameters and the network's forward pass on them.

    The fp32 parameters stay the master copy (what the optimiser updates, what model.pt holds);
    ``tensors()`` returns bf16 copies, re-cast only when a master tensor changed since the last
    call (an in-place update bumps a tensor's version counter; the optimiser's step is marked with
    ``mark_stale``), so a target network is cast once per sync and the online network once per
    gradient step, shared by the step and the greedy action. The copies of trainable parameters
    are autograd leaves: their gradients (bf16) are what ``td_update`` copies into the masters'
    fp32 ``.grad``.

    ``forward`` computes exactly the function of ``QNetwork.forward`` (to bf16 rounding), laid out
    for oneDNN's bf16 kernels (measured, ``benchmarks/bf16.py``):

    * conv1 (8x8, stride 4, on 3 channels) reads the frame as (84, 21, 12): each row's 4
      neighbouring pixels of 3 channels as 12 channels, a free view of the NHWC frame, and runs as
      an 8x2 convolution of stride (4, 1) on them, with the weights rearranged to match. Same sums,
      about half the time of a 3-channel convolution on the AMX kernels;
    * the 1/255 of ``to_network_input`` is folded into conv1's weights (pixels 0..255 are exact in
      bf16), saving a pass over the batch;
    * conv4 (7x7 on a 7x7 map: one output position) is the matrix product it is, which oneDNN runs
      without reordering its 627,200 weights first (the reorder alone costs more than the product
      at batch 1);
    * the dueling head (1,608 weights, a tiny share of the work) stays in fp32 on the master weights
      themselves, so Q-values, TD errors and the greedy argmax are not rounded to bf16's 8 bits
      (two actions' Q-values a rounding step apart would otherwise tie, and argmax would break
      every tie towards action 0).

    A ``TemplateQNetwork`` runs the same way, without biases, its head reading conv4's halves.
    """

    def __init__(self, net: QNetwork) -> None:
        self.names = [name for name, _ in net.named_parameters()]
        self._masters = [p for _, p in net.named_parameters()]
        # where forward's weights and biases sit in tensors(); None: the network has none
        self._slots = [self.names.index(n) if n in self.names else None for n in _FORWARD_ORDER]
        self._split_head = isinstance(net, TemplateQNetwork)
        self._trunk = sum(not name.startswith(_HEAD) for name in self.names)  # conv1 ... conv4
        self._copies: list[torch.Tensor] = []
        self._stamp: tuple | None = None
        self._stale = True

    def _current_stamp(self) -> tuple:
        return tuple((p.data_ptr(), p._version, p.requires_grad) for p in self._masters)

    def _copy_of(self, name: str, master: nn.Parameter) -> torch.Tensor:
        if name.startswith(_HEAD):
            return master  # the head computes in fp32 on the master itself
        # conv2 and conv3 channels-last like their inputs (else every call converts the weights
        # first); conv1's weights are rearranged in forward, conv4's must be NCHW for its view.
        layout = (torch.channels_last if name.startswith(_CHANNELS_LAST)
                  else torch.contiguous_format)
        return (master.detach().to(torch.bfloat16, memory_format=layout)
                .requires_grad_(master.requires_grad))

    def mark_stale(self) -> None:
        """Re-cast at the next ``tensors()``: for updates that bump no version counter (the fused
        Adam kernel writes its parameters in place without bumping them)."""
        self._stale = True

    def tensors(self) -> list[torch.Tensor]:
        """The bf16 copies, in ``named_parameters`` order, re-cast if any master changed."""
        stamp = self._current_stamp()
        if self._stale or stamp != self._stamp:
            with torch.no_grad():
                same_leaves = (self._stamp is not None
                               and [s[2] for s in stamp] == [s[2] for s in self._stamp])
                if same_leaves:
                    torch._foreach_copy_(self._copies[:self._trunk], self._masters[:self._trunk])
                else:  # first use, or a parameter frozen or unfrozen since
                    self._copies = [self._copy_of(name, p)
                                    for name, p in zip(self.names, self._masters, strict=True)]
            self._stamp, self._stale = self._current_stamp(), False
        return self._copies

    def leaves_of(self, params: list[nn.Parameter]) -> list[torch.Tensor]:
        """The tensors ``forward`` computes with for ``params`` (masters of this network), in
        their order: the bf16 copy, or for the head the master itself."""
        index = {id(p): i for i, p in enumerate(self._masters)}
        copies = self.tensors()
        return [copies[index[id(p)]] for p in params]

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """Q-values (batch, 7), float32, of uint8 frames (batch, 84, 84, 3), as QNetwork.forward."""
        copies = self.tensors()
        (w1, b1, w2, b2, w3, b3, w4, b4, w_value, b_value, w_adv, b_adv) = (
            None if i is None else copies[i] for i in self._slots)
        batch = obs.shape[0]
        # (batch, 84, 84, 3) -> (batch, 12, 84, 21): channel 3 * j + c is pixel 4 * x + j's c.
        images = obs.to(torch.bfloat16).view(batch, 84, 21, 12).permute(0, 3, 1, 2)
        out = w1.shape[0]
        # w1[o, c, ky, 4 * bx + j] -> [o, 3 * j + c, ky, bx], times 1/255 (to_network_input).
        w1_rows = w1.reshape(out, 3, 8, 2, 4).permute(0, 4, 1, 2, 3).reshape(out, 12, 8, 2)
        w1_rows = (w1_rows * (1.0 / 255.0)).contiguous(memory_format=torch.channels_last)
        x = _conv_relu(images, w1_rows, b1, (4, 1))
        x = _conv_relu(x, w2, b2, (2, 2))
        x = _conv_relu(x, w3, b3, (1, 1))
        # conv4 covers its whole 7 x 7 input: a product with the (c, h, w)-flattened map; for one
        # frame (the greedy action) a matrix-vector product, ~half of oneDNN's one-row matmul.
        x = x.contiguous().view(batch, -1)
        w4 = w4.view(w4.shape[0], -1)
        if batch == 1 and not torch.is_grad_enabled():
            product = torch.mv(w4, x[0])
            features = F.relu(product if b4 is None else product + b4).unsqueeze(0)
        else:
            features = F.relu(F.linear(x, w4, b4))
        features = features.to(torch.float32)
        if self._split_head:  # TemplateQNetwork: conv4's first half -> A, second half -> V
            advantage = F.linear(features[:, :TEMPLATE_HALF], w_adv)
            value = F.linear(features[:, TEMPLATE_HALF:], w_value)
        else:
            value = F.linear(features, w_value, b_value)
            advantage = F.linear(features, w_adv, b_adv)
        return value + advantage - advantage.mean(dim=1, keepdim=True)


def _conv_relu(x: torch.Tensor, weight: torch.Tensor, bias: torch.Tensor | None,
               stride: tuple[int, int]) -> torch.Tensor:
    """relu(conv2d(x)) (no padding); without autograd (the target network, the greedy action)
    as one oneDNN primitive with the ReLU fused, which gives the same bits (ReLU commutes with
    the rounding to bf16) and saves a pass over the activations."""
    if not torch.is_grad_enabled() and _FUSED_CONV_RELU is not None:
        return _FUSED_CONV_RELU(x, weight, bias, [0, 0], list(stride), [1, 1], 1, "relu",
                                [None], "")
    return F.relu(F.conv2d(x, weight, bias, stride=stride))


_FUSED_CONV_RELU = getattr(torch.ops.mkldnn, "_convolution_pointwise", None)

_HEAD = ("fc_value.", "fc_advantage.")
"""Parameter name prefixes of the dueling head: computed in fp32 by ``Bf16Weights``."""
_CHANNELS_LAST = ("conv_trunk.conv2.weight", "conv_trunk.conv3.weight")
_FORWARD_ORDER = tuple(f"{_MODULE_PATHS[layer]}.{kind}" for layer in LAYERS
                       for kind in ("weight", "bias"))
"""The parameters ``Bf16Weights.forward`` computes with, in its order (conv1.weight, conv1.bias,
..., fc_advantage.bias)."""

_BF16_WEIGHTS: weakref.WeakKeyDictionary[nn.Module, Bf16Weights] = weakref.WeakKeyDictionary()


def bf16_weights(net: QNetwork) -> Bf16Weights:
    """The ``Bf16Weights`` of ``net``, made on first use and kept while ``net`` lives."""
    weights = _BF16_WEIGHTS.get(net)
    if weights is None:
        weights = _BF16_WEIGHTS[net] = Bf16Weights(net)
    return weights


# --- The learner's moves in bf16 (``dqn.train`` and ``dqn.td_update`` call them in bf16) --------


def prepare_network(q_network: nn.Module) -> nn.Module:
    """Lay out the fp32 masters for bf16 (in place; returns ``q_network``): the masters feed no
    convolution here (``Bf16Weights`` does), only Adam, whose fused kernel is faster on dense NCHW
    tensors than on the fp32 network's channels-last ones (benchmarks/bf16.py measures it).
    model.pt is contiguous either way (``checkpoint.write_checkpoint``)."""
    return q_network.to(memory_format=torch.contiguous_format)


def greedy_action(q_network: nn.Module, obs_tensor: torch.Tensor) -> int:
    """argmax_a Q(s, a) of one frame (a (1, 84, 84, 3) uint8 tensor) on ``q_network``'s bf16
    copies: the copies the next gradient step reuses."""
    weights = bf16_weights(q_network)
    weights.tensors()  # re-cast outside inference mode: the copies are autograd leaves
    with torch.inference_mode():
        return int(weights.forward(obs_tensor).argmax(dim=1))


Loss = Callable[[Callable, Callable, Batch, DQNConfig], torch.Tensor]


def td_update(q_network: nn.Module, target_network: nn.Module, optimizer: torch.optim.Optimizer,
              trainable: list[nn.Parameter], batch: Batch, cfg: DQNConfig, loss: Loss) -> float:
    """``dqn.td_update`` in bf16: ``loss`` (``dqn.td_loss``, which ``dqn.td_update`` passes in)
    with both forward passes and the backward pass on the bf16 copies (the conv trunk on the AMX
    units, the head in fp32), then the bf16 gradients cast into the fp32 masters' ``.grad``,
    clipped and applied by Adam in fp32 as the reference does. Returns the loss before the step."""
    online, target = bf16_weights(q_network), bf16_weights(target_network)
    value = loss(online.forward, target.forward, batch, cfg)
    gradients = torch.autograd.grad(value, online.leaves_of(trainable))
    for p in trainable:
        if p.grad is None:
            p.grad = torch.empty_like(p)
    torch._foreach_copy_([p.grad for p in trainable], list(gradients))
    if cfg.max_grad_norm is not None:
        nn.utils.clip_grad_norm_(trainable, cfg.max_grad_norm)
    optimizer.step()
    online.mark_stale()  # the fused Adam kernel bumps no version counter
    return value.item()
