"""constellation.Network: from NumPy/PyTorch weights, to and from network files, evaluation."""
import json
import subprocess

import numpy as np
import pytest
import torch

import constellation
from conftest import REPO, run_cli


def torch_mlp(sizes, seed):
    torch.manual_seed(seed)
    layers = []
    for k in range(len(sizes) - 1):
        layers.append(torch.nn.Linear(sizes[k], sizes[k + 1]))
        if k + 2 < len(sizes):
            layers.append(torch.nn.ReLU())
    return torch.nn.Sequential(*layers).double()


def from_torch(model):
    linears = [l for l in model if isinstance(l, torch.nn.Linear)]
    return constellation.Network([l.weight.detach().numpy() for l in linears],
                                 [l.bias.detach().numpy() for l in linears])


def test_torch_sequential_weights_give_torchs_outputs():
    model = torch_mlp([62, 64, 64, 1], seed=3)
    net = from_torch(model)
    assert net.sizes == [62, 64, 64, 1]
    assert (net.input_size, net.output_size, net.num_layers, net.num_hidden_neurons) == (62, 1, 3,
                                                                                          128)
    x = np.random.default_rng(5).normal(size=(1000, 62))
    with torch.no_grad():
        expected = model(torch.from_numpy(x)).numpy()
    got = net.evaluate(x)
    assert got.shape == (1000, 1) and got.dtype == np.float64
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12)
    np.testing.assert_allclose(net(x[7]), expected[7], rtol=0, atol=1e-12)
    assert net(x[7]).shape == (1,)


def test_float32_weights_are_converted():
    model = torch_mlp([3, 5, 2], seed=1).float()
    net = from_torch(model)
    w = model[0].weight.detach().numpy()
    np.testing.assert_array_equal(net.weights[0], w.astype(np.float64))
    assert net.weights[0].dtype == np.float64 and net.biases[1].shape == (2,)


def test_weights_round_trip_through_a_network_file(tmp_path, cli):
    net = from_torch(torch_mlp([4, 6, 6, 1], seed=2))
    path = tmp_path / "net.json"
    net.save(str(path))
    back = constellation.Network.load(str(path))
    for a, b in zip(net.weights + net.biases, back.weights + back.biases):
        np.testing.assert_array_equal(a, b)
    # The CLI evaluates the saved file to the same number.
    x = np.array([0.3, -1.2, 0.7, 2.0])
    code, out, err = run_cli(cli, "eval", path, "--input", ",".join(repr(v) for v in x))
    assert code == 0, err
    assert out["output"][0] == net(x)[0]


def test_loads_the_shipped_networks():
    net = constellation.Network.load(str(REPO / "datasets/networks/random_62x8x8x1_seed7.json"))
    assert net.sizes == [62, 8, 8, 1]
    state = np.linspace(-1, 1, 60)
    cost = net.condition_on_state(state)
    a = np.array([0.1, -0.2])
    assert cost.input_size == 2
    np.testing.assert_allclose(cost(a), net(np.concatenate([state, a])), rtol=0, atol=1e-12)
    assert "62, 8, 8, 1" in repr(net)


def test_bad_networks_raise_value_error():
    W = np.ones((3, 2))
    with pytest.raises(ValueError, match="2 weight matrices but 1 bias"):
        constellation.Network([W, W], [np.ones(3)])
    with pytest.raises(ValueError, match=r"biases\[0\]: expected a 1-D array of shape \(out=3,\)"):
        constellation.Network([W], [np.ones(2)])
    with pytest.raises(ValueError, match=r"weights\[0\]: expected a 2-D array"):
        constellation.Network([np.ones(3)], [np.ones(3)])
    with pytest.raises(ValueError):  # layers do not chain: 3 outputs into 4 inputs
        constellation.Network([W, np.ones((1, 4))], [np.ones(3), np.ones(1)])
    bad = W.copy()
    bad[1, 0] = np.nan
    with pytest.raises(ValueError, match=r"weights\[0\]\[1, 0\] is nan"):
        constellation.Network([bad], [np.ones(3)])
    with pytest.raises(ValueError, match="at least one layer"):
        constellation.Network([], [])
    with pytest.raises(ValueError, match="not an array of numbers"):
        constellation.Network([[["a", "b"]]], [[1.0]])


def test_bad_inputs_raise_value_error():
    net = constellation.Network([np.eye(2)], [np.zeros(2)])
    with pytest.raises(ValueError, match=r"x: expected shape \(in=2,\) or \(n, in=2\), got shape \(3,\)"):
        net(np.ones(3))
    with pytest.raises(ValueError, match=r"x\[1, 0\] is inf"):
        net(np.array([[0.0, 0.0], [np.inf, 0.0]]))
    with pytest.raises(ValueError, match="is a string"):
        net("12")
