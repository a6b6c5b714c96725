"""Plain data between the batch grader and a learner's kernel: JSON, with arrays as ``.npy`` bytes, never pickle.

A message is a 4-byte big-endian length and that many bytes of UTF-8 JSON. Values are JSON numbers, strings,
booleans, null and arrays (Python lists); everything else is an object with one tag key: ``tuple``, ``dict``,
``array`` (a small numeric array: its numbers, dtype and shape), ``ndarray`` and ``npscalar`` (``.npy`` bytes in
base64, loaded with ``allow_pickle=False``), ``tensor`` (an array, plus ``requires_grad``), ``generator`` (a numpy Generator's bit-generator state), ``module`` (a
``torch.nn.Sequential`` of Linear / ReLU / Tanh layers: its layers and weights) and ``opaque`` (the type name of
a value that cannot travel). Decoding never runs code from the message: a malformed message is a WireError.
"""

from __future__ import annotations

import base64
import io
import json
import socket
import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np

MAX_MESSAGE = 64 * 2**20  # bytes: a larger answer is refused rather than read into memory
SMALL = 1024  # arrays up to this size travel as JSON numbers (exact for every int and float dtype), not .npy
_LAYERS = ("Linear", "ReLU", "Tanh")


class WireError(Exception):
    """A message could not be sent, received or decoded (a closed connection, garbage, an oversized answer)."""


class Opaque:
    """Stands in, on the grader's side, for a returned value that cannot travel as data; named after its type."""


def send(sock: socket.socket, message: Any) -> None:
    """Send one JSON message (already encoded with :func:`encode` where it holds arrays)."""
    data = json.dumps(message).encode("utf-8")
    if len(data) > MAX_MESSAGE:
        raise WireError(f"a message of {len(data):,} bytes is over the limit of {MAX_MESSAGE:,}")
    try:
        sock.sendall(len(data).to_bytes(4, "big") + data)
    except OSError as err:
        raise WireError(f"the connection broke while sending ({err})") from None


def receive(sock: socket.socket, deadline: float | None = None) -> Any:
    """Receive one JSON message, whole before ``deadline`` (``time.monotonic()``; TimeoutError after it, however
    the bytes trickle in); a closed connection, an oversized length or invalid JSON raise WireError."""
    size = int.from_bytes(_read_exactly(sock, 4, deadline), "big")
    if size > MAX_MESSAGE:
        raise WireError(f"an answer of {size:,} bytes is over the limit of {MAX_MESSAGE:,}")
    try:
        return json.loads(_read_exactly(sock, size, deadline).decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError) as err:
        raise WireError(f"an answer was not valid JSON ({type(err).__name__})") from None


def _read_exactly(sock: socket.socket, size: int, deadline: float | None) -> bytes:
    chunks, left = [], size
    while left:
        if deadline is not None:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise TimeoutError("past the deadline")
            sock.settimeout(remaining)
        try:
            chunk = sock.recv(min(left, 1 << 20))
        except TimeoutError:
            raise  # the caller's wall-clock backstop
        except OSError as err:
            raise WireError(f"the connection broke ({err})") from None
        if not chunk:
            raise WireError("the connection was closed")
        chunks.append(chunk)
        left -= len(chunk)
    return b"".join(chunks)


def _array(array: np.ndarray) -> dict:
    """A numeric array as data: small ones as JSON numbers with dtype and shape, others as .npy bytes."""
    if array.size <= SMALL and array.dtype.kind in "biuf" and array.dtype.fields is None:
        return {"array": array.ravel().tolist(), "dtype": array.dtype.str, "shape": list(array.shape)}
    return {"ndarray": _npy(array)}


def _from_array(data: Any) -> np.ndarray:
    if not isinstance(data, dict):
        raise WireError("an array was not sent as an object")
    if "ndarray" in data:
        return _from_npy(data["ndarray"])
    dtype = np.dtype(str(data["dtype"]))
    if dtype.kind not in "biuf" or dtype.fields is not None:
        raise WireError(f"arrays of dtype {dtype} do not travel as numbers")
    values = data["array"]
    if not isinstance(values, list) or not all(isinstance(v, (int, float)) for v in values):
        raise WireError("an array's numbers are not a flat list of numbers")
    return np.array(values, dtype=dtype).reshape([int(n) for n in data["shape"]])


def _npy(array: np.ndarray) -> str:
    buffer = io.BytesIO()
    np.save(buffer, array, allow_pickle=False)
    return base64.b64encode(buffer.getvalue()).decode("ascii")


def _from_npy(text: Any) -> np.ndarray:
    if not isinstance(text, str):
        raise WireError("an array was not sent as base64 text")
    try:
        return np.load(io.BytesIO(base64.b64decode(text, validate=True)), allow_pickle=False)
    except (ValueError, OSError, EOFError) as err:
        raise WireError(f"an array could not be read ({err})") from None


def _torch():
    return sys.modules.get("torch")


def encode(value: Any, grad_inputs: list | None = None, wrt: list | None = None) -> Any:
    """``value`` as JSON-ready data. Tensors that require a gradient are appended to ``grad_inputs`` (in order);
    with ``wrt`` (tensors), each such tensor also carries its Jacobian with respect to each tensor of ``wrt``."""
    torch = _torch()
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, (int, float)) and type(value) in (int, float):
        return value
    if isinstance(value, np.ndarray) and value.dtype != object:
        return _array(value)
    if isinstance(value, np.generic) and not isinstance(value, np.object_):
        return {"npscalar": _array(np.asarray(value))}
    if isinstance(value, np.random.Generator):
        return {"generator": value.bit_generator.state}
    if isinstance(value, list):
        return [encode(v, grad_inputs, wrt) for v in value]
    if isinstance(value, tuple):
        return {"tuple": [encode(v, grad_inputs, wrt) for v in value]}
    if isinstance(value, dict) and all(isinstance(k, str) for k in value):
        return {"dict": {k: encode(v, grad_inputs, wrt) for k, v in value.items()}}
    if torch is not None and isinstance(value, torch.Tensor):
        if grad_inputs is not None and value.requires_grad:
            grad_inputs.append(value)
        data = {"tensor": _array(value.detach().cpu().numpy()), "requires_grad": bool(value.requires_grad)}
        if wrt and value.requires_grad:
            data["jacobians"] = [None if j is None else _array(j) for j in _jacobians(value, wrt)]
        return data
    if torch is not None and isinstance(value, torch.nn.Sequential) and _layers(value) is not None:
        state = {k: _array(v.detach().cpu().numpy()) for k, v in value.state_dict().items()}
        return {"module": _layers(value), "state": state}
    return {"opaque": type(value).__name__[:80]}


def _jacobians(out, wrt: list) -> list:
    """d out / d x for each tensor x of ``wrt``, as arrays of shape out.shape + x.shape (None where unused)."""
    import torch

    if not out.is_floating_point() or out.numel() * sum(x.numel() for x in wrt) > 2**20:
        return [None] * len(wrt)
    flat = out.reshape(-1)
    jacobians = [np.zeros((flat.numel(), *x.shape)) for x in wrt]
    used = [False] * len(wrt)
    for k in range(flat.numel()):
        try:
            grads = torch.autograd.grad(flat[k], wrt, retain_graph=True, allow_unused=True)
        except RuntimeError:  # no graph at all: a fresh tensor made with requires_grad=True
            return [None] * len(wrt)
        for i, grad in enumerate(grads):
            if grad is not None:
                jacobians[i][k] = grad.detach().cpu().numpy()
                used[i] = True
    return [j.reshape(*out.shape, *x.shape) if u else None for j, x, u in zip(jacobians, wrt, used)]


def _layers(module) -> list | None:
    """The layer list of a Sequential of Linear / ReLU / Tanh layers, or None for any other module."""
    layers = []
    for layer in module:
        name = type(layer).__name__
        if name not in _LAYERS or type(layer).__module__.split(".")[0] != "torch":
            return None
        layers.append([name, layer.in_features, layer.out_features, layer.bias is not None]
                      if name == "Linear" else [name])
    return layers


def decode(data: Any, grad_inputs: list | None = None, wrt: list | None = None) -> Any:
    """The value that :func:`encode` turned into ``data``; a malformed ``data`` raises WireError.

    Decoded tensors that require a gradient are appended to ``grad_inputs``. A tensor sent with Jacobians becomes,
    for the tensors ``wrt``, y = value + sum_x J_x (x - x.detach()): its value is the one sent and its gradient
    with respect to each x is the learner's, so the check can call ``backward()`` on it as on the original.
    """
    try:
        return _decode(data, grad_inputs, wrt)
    except WireError:
        raise
    except (KeyError, TypeError, ValueError, IndexError, AttributeError, RecursionError) as err:
        raise WireError(f"a value could not be decoded ({type(err).__name__}: {str(err)[:200]})") from None


def _decode(data: Any, grad_inputs: list | None, wrt: list | None) -> Any:
    if data is None or isinstance(data, (bool, int, float, str)):
        return data
    if isinstance(data, list):
        return [_decode(v, grad_inputs, wrt) for v in data]
    if not isinstance(data, dict) or not data:
        raise WireError(f"unexpected data of type {type(data).__name__}")
    tag = next(iter(data))
    decoders: dict[str, Callable[[], Any]] = {
        "tuple": lambda: tuple(_decode(v, grad_inputs, wrt) for v in data["tuple"]),
        "dict": lambda: {str(k): _decode(v, grad_inputs, wrt) for k, v in data["dict"].items()},
        "array": lambda: _from_array(data),
        "ndarray": lambda: _from_npy(data["ndarray"]),
        "npscalar": lambda: _from_array(data["npscalar"])[()],
        "generator": lambda: _generator(data["generator"]),
        "tensor": lambda: _tensor(data, grad_inputs, wrt),
        "module": lambda: _module(data),
        "opaque": lambda: type(str(data["opaque"])[:80], (Opaque,), {})(),
    }
    if tag not in decoders:
        raise WireError(f"unknown tag {tag[:40]!r}")
    return decoders[tag]()


def _generator(state: Any) -> np.random.Generator:
    if not isinstance(state, dict) or state.get("bit_generator") != "PCG64":
        raise WireError("a random generator must be numpy's default PCG64")
    bits = np.random.PCG64(0)  # a fixed seed only to skip gathering OS entropy: the state is set next
    bits.state = state
    return np.random.Generator(bits)


def _tensor(data: dict, grad_inputs: list | None, wrt: list | None):
    import torch

    tensor = torch.from_numpy(np.array(_from_array(data["tensor"])))
    if data.get("requires_grad") is not True or not tensor.is_floating_point():
        return tensor
    jacobians = data.get("jacobians") or []
    if wrt and len(jacobians) == len(wrt) and any(j is not None for j in jacobians):
        for x, j in zip(wrt, jacobians):
            if j is not None:
                jacobian = torch.from_numpy(np.array(_from_array(j))).to(tensor.dtype)
                if tuple(jacobian.shape) != tuple(tensor.shape) + tuple(x.shape):
                    raise WireError("a gradient came back with the wrong shape")
                tensor = tensor + torch.tensordot(jacobian, (x - x.detach()).to(tensor.dtype), dims=x.dim())
        return tensor
    tensor.requires_grad_(True)
    if grad_inputs is not None:
        grad_inputs.append(tensor)
    return tensor


def _module(data: dict):
    import torch

    layers = []
    for spec in data["module"]:
        if spec[0] == "Linear":
            layers.append(torch.nn.Linear(int(spec[1]), int(spec[2]), bias=bool(spec[3])))
        elif spec[0] in ("ReLU", "Tanh"):
            layers.append(getattr(torch.nn, spec[0])())
        else:
            raise WireError(f"unknown layer {str(spec[0])[:40]!r}")
    module = torch.nn.Sequential(*layers)
    load_state(module, data["state"])
    return module


def load_state(module, state: dict) -> None:
    """Copy the arrays of ``state`` into ``module``'s parameters and buffers in place (names and shapes must match)."""
    import torch

    own = module.state_dict()
    if not isinstance(state, dict) or set(state) != set(own):
        raise WireError("a network came back with other parameters than it was sent with")
    with torch.no_grad():
        for name, target in own.items():
            array = _from_array(state[name])
            if array.shape != tuple(target.shape):
                raise WireError(f"parameter {name} came back with shape {array.shape}, not {tuple(target.shape)}")
            target.copy_(torch.from_numpy(np.array(array)))
