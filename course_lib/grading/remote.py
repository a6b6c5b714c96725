"""Calling a learner's function across the process boundary: the grader holds the inputs, the kernel computes.

The batch grader runs ``serve(address)`` in the learner's kernel after the notebook. For each exercise it sends
the declared function name; the kernel answers whether that name is a function written in the notebook, then
forks a child with a CPU-time limit (``RLIMIT_CPU``) that answers calls: the grader's :class:`RemoteFunction`
sends the arguments as data (:mod:`course_lib.grading.wire`), the child calls the learner's function on them and
sends back the result, the arguments' state after the call (in-place updates), what the function printed and
any exception. The check itself, the reference and the hint all run in the grader; a kernel can only send data.
"""

from __future__ import annotations

import builtins
import functools
import os
import socket
import sys
from pathlib import Path
from typing import Any

import numpy as np

from course_lib.grading import wire
from course_lib.grading.runner import (
    PRINT_LIMIT,
    PRINT_SHOWN,
    _BoundedWriter,
    _describe_exception,
    _PrintFlood,
)


class CallEnded(BaseException):
    """The learner's side stopped answering during a call; ``learner_description`` says how, for the verdict."""

    def __init__(self, description: str) -> None:
        super().__init__(description)
        self.learner_description = description


class RemoteFunction:
    """The learner's function as the grader calls it: arguments go to the kernel as data, the answer comes back.

    In-place changes the learner's function makes to array, tensor, network or generator arguments are copied
    back into the grader's own arguments, so a check reads them as if it had called the function itself.
    """

    def __init__(self, conn: socket.socket, deadline: float, cpu_seconds: int) -> None:
        self.conn, self.deadline, self.cpu_seconds = conn, deadline, cpu_seconds
        self.ended = False  # the child answering this exercise's calls has ended
        self.lost = False  # the connection to the kernel is gone (no further exercise can be asked)

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        if self.ended:
            raise CallEnded("the learner's side had already stopped answering")
        inputs: list = []
        wire.send(self.conn, {"op": "call", "args": wire.encode(list(args), inputs),
                              "kwargs": wire.encode(kwargs, inputs)})
        reply = self.receive()
        if not isinstance(reply, dict) or reply.get("op") != "answer":
            self.ended = True
            raise CallEnded(self._ending(reply))
        try:
            _copy_back(list(args), wire.decode(reply.get("after")))
            _copy_back(kwargs, wire.decode(reply.get("after_kwargs")))
            _replay_prints(str(reply.get("printed", ""))[:PRINT_SHOWN], reply.get("printed_count", 0))
            if "raised" in reply:
                raise _reraise(reply["raised"])
            return wire.decode(reply.get("result"), wrt=inputs)
        except wire.WireError as err:
            raise CallEnded(f"The grader could not read what your function returned ({err}).") from None

    def receive(self) -> Any:
        """The next message from the kernel, whole before the wall-clock deadline of this exercise."""
        try:
            return wire.receive(self.conn, self.deadline)
        except TimeoutError:
            self.ended = self.lost = True
            raise CallEnded("The kernel did not answer within the wall-clock backstop of this exercise.") from None
        except wire.WireError as err:
            self.ended = self.lost = True
            raise CallEnded(f"The kernel stopped answering ({err}).") from None

    def _ending(self, reply: Any) -> str:
        """The verdict for a child that ended during a call (its exit status, as the kernel reported it)."""
        if isinstance(reply, dict) and reply.get("op") == "ended":
            if reply.get("signal") and reply.get("cpu_exceeded"):
                return (f"Your function did not finish within {self.cpu_seconds} s of CPU time: look for an "
                        "infinite loop (a `while` whose condition never becomes false) or a far too large "
                        "computation.")
            if reply.get("signal"):
                return f"Your code was killed by signal {int(reply['signal'])} before the check finished."
            return (f"Your code ended the process with exit status {int(reply.get('status', 0))} (os._exit?) "
                    "before the check finished.")
        return "The kernel sent something other than an answer."


def _copy_back(originals: Any, after: Any) -> None:
    """Write the state the arguments had after the call into the grader's argument objects, where it fits."""
    import torch

    if isinstance(originals, (list, tuple)) and isinstance(after, (list, tuple)) and len(originals) == len(after):
        for original, new in zip(originals, after):
            _copy_back(original, new)
    elif isinstance(originals, dict) and isinstance(after, dict):
        for key, original in originals.items():
            _copy_back(original, after.get(key))
    elif isinstance(originals, np.ndarray) and isinstance(after, np.ndarray) and originals.flags.writeable:
        if after.shape == originals.shape:
            np.copyto(originals, after, casting="unsafe")
    elif isinstance(originals, torch.Tensor) and isinstance(after, torch.Tensor):
        if after.shape == originals.shape:
            with torch.no_grad():
                originals.copy_(after)
    elif isinstance(originals, torch.nn.Module) and isinstance(after, torch.nn.Module):
        wire.load_state(originals, {k: wire._array(v.numpy()) for k, v in after.state_dict().items()})
    elif isinstance(originals, np.random.Generator) and isinstance(after, np.random.Generator):
        originals.bit_generator.state = after.bit_generator.state


def _replay_prints(text: str, count: Any) -> None:
    """Show the grader's output capture what the learner's function printed (and count what was cut)."""
    sys.stdout.write(text)
    if isinstance(sys.stdout, _BoundedWriter) and isinstance(count, int) and count > len(text):
        sys.stdout.skip(count - len(text))


def _reraise(raised: Any) -> BaseException:
    """The exception to raise in the grader for one the learner's function raised in the kernel."""
    if not isinstance(raised, dict):
        return CallEnded("The kernel sent a malformed exception.")
    name = str(raised.get("type", ""))
    if name == "flood":
        return _PrintFlood()
    if name in ("NotImplementedError", "SystemExit", "KeyboardInterrupt"):
        return getattr(builtins, name)()
    kind = getattr(builtins, name, None)
    err = kind(str(raised.get("message", ""))[:500]) if isinstance(kind, type) and issubclass(kind, Exception) \
        else RuntimeError(name[:80])
    err.learner_description = str(raised.get("described", name))[:2000]
    return err


# ---------------------------------------------------------------------------------------- the kernel's side


def serve(address: str) -> None:
    """Answer the grader's calls in this kernel (run by the batch grader after the notebook's cells)."""
    namespace = _user_namespace()
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as conn:
        conn.connect(address)
        while True:
            request = wire.receive(conn)
            if not isinstance(request, dict) or request.get("op") != "exercise":
                return
            fn = namespace.get(str(request.get("name")))
            problem = origin(fn, str(request.get("name")))
            wire.send(conn, {"op": "found", "problem": problem})
            if problem is None:
                _serve_exercise(conn, fn, int(request.get("cpu_seconds", 10)), request.get("references") or [])


def _user_namespace() -> dict:
    try:
        return get_ipython().user_ns  # defined in an IPython kernel
    except NameError:
        import __main__

        return vars(__main__)


def origin(fn: Any, name: str) -> str | None:
    """None for a function written in the notebook; otherwise what the name holds, as a verdict."""
    if fn is None:
        return f"There is no function named `{name}` in the notebook (define it with exactly that name)."
    target = fn
    while isinstance(target, functools.partial):
        target = target.func
    target = getattr(target, "__func__", target)
    module = str(getattr(target, "__module__", "") or "")
    if module.split(".")[0] == "course_lib":
        return (f"`{name}` uses the library's implementation ({module}.{getattr(target, '__qualname__', '')}), "
                "not a function written in the notebook.")
    code = getattr(target, "__code__", None) or getattr(vars(type(target)).get("__call__"), "__code__", None)
    if not callable(fn) or code is None:
        return f"`{name}` is a {type(fn).__name__}, not a function written in the notebook."
    if not _in_notebook(code.co_filename):
        return f"`{name}` is defined outside the notebook (in {code.co_filename}), not in one of its cells."
    return None


def _in_notebook(filename: str) -> bool:
    """Whether code comes from a notebook cell (IPython's cell files, or the kernel's classic input names)."""
    return Path(filename).parent.name.startswith("ipykernel_") or filename.startswith("<ipython-input-")


def _serve_exercise(conn: socket.socket, fn, cpu_seconds: int, references: list) -> None:
    """Answer the calls of one exercise in a forked child limited to ``cpu_seconds`` of CPU; report how it ended.

    In the child, the library's functions named in ``references`` (the exercise's reference) are tripwires: a
    learner's function that calls one, however it found it, is answered with "calls the library's implementation".
    """
    sys.stdout.flush()
    sys.stderr.flush()
    pid = os.fork()
    if pid == 0:  # child: never return from this branch
        try:
            import resource

            resource.setrlimit(resource.RLIMIT_CPU, (cpu_seconds, cpu_seconds + 1))
            if "torch" in sys.modules:
                sys.modules["torch"].set_num_threads(1)  # OpenMP pools do not survive fork
            _answer_calls(conn, fn, _set_tripwires(references))
        finally:
            os._exit(0)
    _, status, usage = os.wait4(pid, 0)
    wire.send(conn, {"op": "ended", "status": os.WEXITSTATUS(status) if os.WIFEXITED(status) else 0,
                     "signal": os.WTERMSIG(status) if os.WIFSIGNALED(status) else 0,
                     "cpu_exceeded": usage.ru_utime + usage.ru_stime >= cpu_seconds - 0.05})


def _tripwire(*args, **kwargs):
    """Replaces the code of a reference function in the answering child (runs with that function's globals)."""
    __import__("sys")._course_reference_called = True
    raise RuntimeError("the course library's implementation of this exercise was called")


def _set_tripwires(references: list) -> list[str]:
    """Turn each (module, qualified name) of the library into a tripwire; returns the names that were set."""
    import importlib

    names = []
    for module_name, qualname in references:
        if str(module_name).startswith("course_lib.grading.") and module_name not in sys.modules:
            continue  # a check module this kernel never loaded: nothing in it can be found and called
        try:
            target = importlib.import_module(str(module_name))
            for part in str(qualname).split("."):
                target = getattr(target, part)
            target.__code__ = _tripwire.__code__
        except (ImportError, AttributeError, ValueError, TypeError):
            continue  # not a plain function of the library (or not importable here): nothing to trip
        names.append(f"{module_name}.{qualname}")
    return names


def _answer_calls(conn: socket.socket, fn, tripwires: list[str] = ()) -> None:
    while True:
        request = wire.receive(conn)
        if not isinstance(request, dict) or request.get("op") != "call":
            return
        reply = answer(fn, request)
        if getattr(sys, "_course_reference_called", False):
            reply = {"op": "answer", "after": reply["after"], "after_kwargs": reply["after_kwargs"],
                     "raised": {"type": "RuntimeError", "described":
                                "Your function calls the library's implementation "
                                f"({' or '.join(tripwires)}): write the exercise yourself in the notebook."}}
        wire.send(conn, reply)


def answer(fn, request: dict) -> dict:
    """Call ``fn`` on the request's arguments; the reply holds the result, the arguments after, prints, errors."""
    inputs: list = []
    args = wire.decode(request.get("args"), inputs)
    kwargs = wire.decode(request.get("kwargs"), inputs)
    writer = _BoundedWriter(hard_limit=10 * PRINT_LIMIT)
    saved = sys.stdout, sys.stderr
    sys.stdout = sys.stderr = writer
    reply: dict = {"op": "answer"}
    try:
        reply["result"] = wire.encode(fn(*args, **kwargs), wrt=inputs)
    except _PrintFlood:
        reply["raised"] = {"type": "flood"}
    except BaseException as err:  # the learner's exception, SystemExit and KeyboardInterrupt included
        reply["raised"] = {"type": type(err).__name__, "message": str(err)[:500],
                           "described": _describe_exception(err)}
    finally:
        sys.stdout, sys.stderr = saved
    reply.update(after=wire.encode(args), after_kwargs=wire.encode(kwargs), printed="".join(writer.kept),
                 printed_count=writer.count)
    return reply
