"""Wall time of one fixed CPU-bound sweep on each backend of runkit.sweep, printed as JSON.

    python -m benchmarks.sweep_scaling [--tasks 16] [--work 20000000] [--json OUT [--force]]

The sweep: --tasks tasks, each summing i * i for i < --work in pure Python (one core, no I/O). It runs on
the local pool with 1 and 2 workers, then on a Ray cluster of 1 and of 2 nodes started here for the purpose
(`ray start --block`, 1 CPU per node, all on this machine, stopped at the end); the results of every run
are checked equal. wall_s is the run_tasks call alone (for Ray: joining the cluster, the tasks, leaving it;
not starting the cluster); speedup is the 1-worker (1-node) wall_s over this one. Run it from the
repository root (Ray's workers import this module from the working directory) on an otherwise idle machine:
the nodes of one machine share its cores.
"""

from __future__ import annotations

import json
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from runkit.cli import ArgumentParser, check_output_file, positive_int
from runkit.errors import UsageError, fail
from runkit.runs import write_json
from runkit.sweep import check_backend, run_tasks

RAY = Path(sys.executable).with_name("ray")
TASKS = 16
"""Default number of tasks in the sweep."""
WORK = 20_000_000
"""Default loop length of each task (about 1.2 s of one core: long enough that pool and Ray start-up do not decide)."""


def spin(n: int) -> int:
    """sum(i * i for i < n): CPU-bound pure Python on one core."""
    return sum(i * i for i in range(n))


@contextmanager
def ray_environment(python_path: Sequence[Path] = ()) -> Iterator[Path]:
    """A short temporary folder for the Ray processes started from this one (RAY_TMPDIR: Ray's socket paths
    live under it), a fresh authentication token (RAY_AUTH_TOKEN), and `python_path` first on PYTHONPATH,
    all set in os.environ until the end, when the folder is removed."""
    folder = Path(tempfile.mkdtemp(prefix="ray", dir="/tmp"))
    paths = [*map(str, python_path), *filter(None, [os.environ.get("PYTHONPATH")])]
    values = {"RAY_TMPDIR": str(folder), "RAY_AUTH_TOKEN": secrets.token_hex(32), "PYTHONPATH": os.pathsep.join(paths)}
    saved = {name: os.environ.get(name) for name in values}
    os.environ.update(values)
    try:
        yield folder
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value
        shutil.rmtree(folder, ignore_errors=True)


@contextmanager
def local_cluster(nodes: int, logs: Path, port: int) -> Iterator[str]:
    """The address of a Ray cluster of `nodes` nodes on this machine (a head on 127.0.0.1:`port`, then the
    others; `ray start --block`, 1 CPU each, logs under `logs`). Each node is its own process group, SIGKILLed
    at the end. Use it inside ray_environment (the nodes and this driver share its token)."""
    address = f"127.0.0.1:{port}"
    common = ["--block", "--num-cpus", "1", "--node-ip-address", "127.0.0.1", "--object-store-memory",
              str(100 * 2**20), "--disable-usage-stats"]  # fmt: skip
    started: list[subprocess.Popen] = []
    try:
        for n in range(nodes):
            args = ["--head", "--port", str(port), "--include-dashboard=false"] if n == 0 else ["--address", address]
            log = logs / f"node{n}.log"
            with log.open("w") as out:
                started.append(subprocess.Popen([str(RAY), "start", *args, *common], stdout=out,
                                                stderr=subprocess.STDOUT, start_new_session=True))  # fmt: skip
            deadline = time.monotonic() + 90
            while "Ray runtime started" not in log.read_text():
                if started[-1].poll() is not None or time.monotonic() > deadline:
                    raise RuntimeError(f"ray start failed: {log.read_text()}")
                time.sleep(0.2)
        yield address
    finally:
        for process in started:
            if process.poll() is None:
                os.killpg(process.pid, signal.SIGKILL)
            process.wait(timeout=30)


def free_port() -> int:
    """A TCP port of 127.0.0.1 that nothing listens on now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def measure(tasks: int, work: int) -> dict[str, Any]:
    """Time the sweep (see the module docstring) on the local pool (1, 2 workers) and on Ray (1, 2 nodes)."""
    items = [work] * tasks
    expected = run_tasks(spin, items[:1], 1) * tasks
    runs: list[dict[str, Any]] = []

    def timed(row: dict[str, Any], **kwargs: Any) -> None:
        started = time.perf_counter()
        if run_tasks(spin, items, **kwargs) != expected:
            raise AssertionError(f"{row}: results differ from the serial run")
        runs.append({**row, "wall_s": round(time.perf_counter() - started, 3)})

    for workers in (1, 2):
        timed({"backend": "local", "workers": workers}, workers=workers)
    with ray_environment() as folder:
        for nodes in (1, 2):
            with local_cluster(nodes, folder, free_port()) as address:
                timed({"backend": "ray", "nodes": nodes}, workers=1, backend="ray", address=address)
    for row in runs:
        base = next(r["wall_s"] for r in runs if r["backend"] == row["backend"])
        row["speedup"] = round(base / row["wall_s"], 2)
    return {"tasks": tasks, "work": work, "cpu_count": os.cpu_count(), "runs": runs}


def main(argv: list[str] | None = None) -> None:
    parser = ArgumentParser(prog="python -m benchmarks.sweep_scaling", description=__doc__)
    parser.add_argument("--tasks", type=positive_int, default=TASKS, help="tasks in the sweep")
    parser.add_argument("--work", type=positive_int, default=WORK, help="loop length of each task")
    parser.add_argument("--json", type=Path, default=None, help="also write the result here")
    parser.add_argument("--force", action="store_true", help="overwrite an existing --json file")
    args = parser.parse_args(argv)
    try:
        check_backend("ray", None)
        if args.json is not None:
            check_output_file(args.json, "--json", args.force)
    except UsageError as err:
        fail(str(err))
    result = measure(args.tasks, args.work)
    print(json.dumps(result, indent=2))
    if args.json is not None:
        write_json(args.json, result)


if __name__ == "__main__":
    main()
