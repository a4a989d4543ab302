"""Run `python -m MODULE ARGS...` commands as forked children of one process that imported the heavy libraries.

A fresh interpreter spends seconds importing torch, SB3 and MuJoCo before a command can refuse its input; this
launcher imports them once, then forks a child per command. The child is a process of its own, as `python -m`
would start it: its working directory, environment, sys.argv and sys.path[0] are set as `python -m` sets them,
its stdout and stderr are the files it is given, an uncaught exception prints its traceback and exits with 1,
exit handlers run at its end, and its exit code is the child's. Unlike a fresh interpreter, every child shares
the launcher's hash seed.

Protocol (one JSON object per line): stdin {"argv": [MODULE, ARG...], "cwd", "env", "stdout", "stderr"}, stdout
{"returncode": N}. Started by test_reliability.py as `python launcher.py`.
"""

from __future__ import annotations

import atexit
import gc
import json
import os
import runpy
import shutil
import signal
import sys
import tempfile
import traceback
from typing import Any

PRELOAD = (
    "numpy",
    "scipy",
    "numba",
    "torch",
    "torch._dynamo",
    "gymnasium",
    "mujoco",
    "stable_baselines3",
    "tqdm",
    "matplotlib",
    "trimesh",
)
"""Third-party only: a project module imported here would make runpy warn when the command runs it.
torch._dynamo is what torch imports lazily on the first optimiser (3 s)."""
TIMEOUT_S = 180
"""A command still running after this long is ended by SIGALRM."""


def _exit_code(err: SystemExit) -> int:
    """What the interpreter exits with for `err` (a non-integer code is printed to stderr, exit 1)."""
    if err.code is None:
        return 0
    if isinstance(err.code, int):
        return err.code
    print(err.code, file=sys.stderr)
    return 1


def _child(request: dict[str, Any]) -> int:
    """Run the request's command in this (forked) process; its exit code. SIGALRM ends it after TIMEOUT_S."""
    signal.alarm(TIMEOUT_S)
    for fd, path in ((1, request["stdout"]), (2, request["stderr"])):  # first: any later failure is reported
        target = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
        os.dup2(target, fd)
        os.close(target)
    stdin = os.open(os.devnull, os.O_RDONLY)  # not the launcher's request pipe
    os.dup2(stdin, 0)
    os.close(stdin)
    sys.stdout = open(1, "w", closefd=False)  # noqa: SIM115 - the process's own streams until it exits
    sys.stderr = open(2, "w", buffering=1, errors="backslashreplace", closefd=False)  # noqa: SIM115
    try:
        os.chdir(request["cwd"])
        os.environ.clear()
        os.environ.update(request["env"])
        module, *args = request["argv"]
        sys.argv = [module, *args]
        sys.path[0] = os.getcwd()
        runpy.run_module(module, run_name="__main__", alter_sys=True)
        return 0
    except SystemExit as err:
        return _exit_code(err)
    except BaseException:
        traceback.print_exc()
        return 1
    finally:
        atexit._run_exitfuncs()  # what the interpreter does at exit: exit handlers, then unreferenced files
        gc.collect()
        sys.stdout.flush()
        sys.stderr.flush()


def run(request: dict[str, Any]) -> int:
    """Fork, run the request in the child, wait; the child's exit code (-14 when SIGALRM ended it)."""
    pid = os.fork()
    if pid == 0:
        code = 1
        try:
            code = _child(request)
        finally:
            os._exit(code)
    _, status = os.waitpid(pid, 0)
    return os.waitstatus_to_exitcode(status)


def main() -> None:
    for name in PRELOAD:
        __import__(name)
    # The children compile the project's modules; the first one's bytecode serves the rest (even under
    # PYTHONDONTWRITEBYTECODE), in a folder of the launcher's own.
    sys.dont_write_bytecode = False
    sys.pycache_prefix = tempfile.mkdtemp(prefix="launcher-pycache-")
    gc.freeze()  # the libraries' objects: a child's garbage collections skip them (a full pass costs 0.3 s)
    print(json.dumps({"ready": True}), flush=True)
    try:
        for line in sys.stdin:
            print(json.dumps({"returncode": run(json.loads(line))}), flush=True)
    finally:
        shutil.rmtree(sys.pycache_prefix, ignore_errors=True)


if __name__ == "__main__":
    main()
