"""The dueling Q-network of §4: layer shapes, names, transfer levels and the dueling identity."""

from __future__ import annotations

import pytest
import torch

from shipcolav.agent.network import (
    LAYERS,
    N_ACTIONS,
    TRANSFER_LEVELS,
    ConvTrunk,
    QNetwork,
    layer_module,
    layer_parameters,
    to_network_input,
)


@pytest.fixture(scope="module")
def net() -> QNetwork:
    torch.manual_seed(0)
    return QNetwork()


def frames(batch: int, seed: int = 0) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    return torch.randint(0, 256, (batch, 84, 84, 3), dtype=torch.uint8, generator=g)


def test_84x84x3_frames_give_one_q_value_per_action(net):
    q = net(frames(2))
    assert q.shape == (2, N_ACTIONS) == (2, 7)  # Table 1: seven actions
    assert q.dtype == torch.float32


def test_conv_stack_ends_at_1x1x200(net):
    """§4: 32@8x8/4, 64@4x4/2, 64@3x3/1, 200@7x7/1 take 84 -> 20 -> 9 -> 7 -> 1."""
    shapes = {}
    hooks = [
        layer_module(net, name).register_forward_hook(
            lambda _m, _i, out, name=name: shapes.__setitem__(name, tuple(out.shape[1:]))
        )
        for name in ("conv1", "conv2", "conv3", "conv4")
    ]
    try:
        net(frames(1))
    finally:
        for h in hooks:
            h.remove()
    assert shapes == {
        "conv1": (32, 20, 20), "conv2": (64, 9, 9), "conv3": (64, 7, 7), "conv4": (200, 1, 1),
    }
    assert net.conv_trunk(to_network_input(frames(3))).shape == (3, 200)


def test_layer_hyperparameters_are_the_papers(net):
    expected = {  # (out channels, kernel, stride), §4
        "conv1": (32, 8, 4), "conv2": (64, 4, 2), "conv3": (64, 3, 1), "conv4": (200, 7, 1),
    }
    for name, (out, kernel, stride) in expected.items():
        conv = layer_module(net, name)
        assert (conv.out_channels, conv.kernel_size, conv.stride) == (
            out, (kernel, kernel), (stride, stride)
        ), name
    assert layer_module(net, "fc_value").weight.shape == (1, 200)
    assert layer_module(net, "fc_advantage").weight.shape == (7, 200)


def test_layer_names_are_fixed_and_cover_the_network(net):
    assert LAYERS == ("conv1", "conv2", "conv3", "conv4", "fc_value", "fc_advantage")
    covered = layer_parameters(net, "4+2fc")
    assert covered == [name for name, _ in net.named_parameters()]
    assert all(any(f".{layer}." in f".{n}" for layer in LAYERS) for n in covered)


def test_transfer_levels_select_the_first_layers():
    """§3.3: level n copies 'the former n convolution layers closer to the input'."""
    assert TRANSFER_LEVELS == {
        "1": ("conv1",),
        "2": ("conv1", "conv2"),
        "3": ("conv1", "conv2", "conv3"),
        "4": ("conv1", "conv2", "conv3", "conv4"),
        "4+2fc": ("conv1", "conv2", "conv3", "conv4", "fc_value", "fc_advantage"),
    }


def test_layer_parameters_names_weights_and_biases(net):
    assert layer_parameters(net, "1") == ["conv_trunk.conv1.weight", "conv_trunk.conv1.bias"]
    assert layer_parameters(net, "4") == [
        f"conv_trunk.conv{i}.{p}" for i in range(1, 5) for p in ("weight", "bias")
    ]
    assert set(layer_parameters(net, "4+2fc")) - set(layer_parameters(net, "4")) == {
        "fc_value.weight", "fc_value.bias", "fc_advantage.weight", "fc_advantage.bias",
    }
    with pytest.raises(ValueError, match="'5'"):
        layer_parameters(net, "5")


def test_q_is_the_value_plus_the_advantage_minus_its_mean(net):
    """Q = V + A - mean(A): Q - mean(Q) = A - mean(A), and mean(Q) = V."""
    parts = {}
    hooks = [
        layer_module(net, name).register_forward_hook(
            lambda _m, _i, out, name=name: parts.__setitem__(name, out.detach())
        )
        for name in ("fc_value", "fc_advantage")
    ]
    try:
        with torch.no_grad():
            q = net(frames(4, seed=1))
    finally:
        for h in hooks:
            h.remove()
    a, v = parts["fc_advantage"], parts["fc_value"]
    torch.testing.assert_close(q - q.mean(1, keepdim=True), a - a.mean(1, keepdim=True))
    torch.testing.assert_close(q.mean(1, keepdim=True), v)


def test_input_is_scaled_to_unit_range_and_left_untouched(net):
    obs = torch.full((1, 84, 84, 3), 255, dtype=torch.uint8)
    images = to_network_input(obs)
    assert images.shape == (1, 3, 84, 84)
    assert images.is_contiguous(memory_format=torch.channels_last)
    assert torch.all(images == 1.0)
    float_obs = obs.to(torch.float32)
    to_network_input(float_obs)
    assert torch.all(float_obs == 255.0)  # no in-place division of the caller's tensor


def test_network_runs_channels_last(net):
    assert net.conv_trunk.conv4.weight.is_contiguous(memory_format=torch.channels_last)


def test_trunk_is_usable_alone():
    trunk = ConvTrunk()
    out = trunk(torch.rand(2, 3, 84, 84))
    assert out.shape == (2, 200)
    assert [n for n, _ in trunk.named_children()][:4] == ["conv1", "conv2", "conv3", "conv4"]


def test_initialisation_is_glorot_uniform_with_zero_bias():
    """§3.3 'uniformly initialized', §4 TensorFlow 2: Keras's Glorot-uniform default."""
    torch.manual_seed(3)
    conv4 = QNetwork().conv_trunk.conv4
    fan_in, fan_out = 64 * 49, 200 * 49
    bound = (6.0 / (fan_in + fan_out)) ** 0.5
    assert conv4.weight.abs().max() <= bound
    assert conv4.weight.abs().max() > 0.9 * bound
    assert torch.all(conv4.bias == 0)
