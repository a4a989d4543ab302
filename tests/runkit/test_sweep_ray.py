"""The sweep runner's Ray backend: the local pool's results, in the order of the items, on a real two-node
cluster (`ray start` twice on this machine, 1 CPU per node) and on a new local Ray instance; a task whose
worker process is killed is rerun; a task's exception comes back as itself."""

import json
import os
import signal
import sys
import time
from pathlib import Path

import pytest

from benchmarks.sweep_scaling import free_port, local_cluster, ray_environment
from runkit.errors import UsageError
from runkit.runs import write_json
from runkit.sweep import RAY_MISSING, run_tasks

pytestmark = pytest.mark.slow  # starts Ray nodes (tens of seconds); run by make test-all

HERE = Path(__file__).resolve().parent
ITEMS = range(6)


def record(task: tuple[int, str, str]) -> dict[str, int]:
    """Item x's result, also written to OUT/x.json, and the worker's parent pid (its node's raylet under Ray)
    to OUT/x.parent. When `kill_marker` names a file that does not exist yet, the task creates it and its
    worker process SIGKILLs itself."""
    x, out, kill_marker = task
    if kill_marker and not Path(kill_marker).exists():
        Path(kill_marker).touch()
        os.kill(os.getpid(), signal.SIGKILL)
    time.sleep(0.2)  # the tasks overlap, so they spread over both nodes
    result = {"item": x, "value": sum(i * i for i in range(1000 * x))}
    write_json(Path(out) / f"{x}.json", result)
    (Path(out) / f"{x}.parent").write_text(str(os.getppid()))
    return result


def fail_on_three(x: int) -> int:
    if x == 3:
        raise ValueError(f"item {x} is bad")
    return x


def tasks(out: Path | str, kill_marker: str = "") -> list[tuple[int, str, str]]:
    return [(x, str(out), kill_marker) for x in ITEMS]


def result_files(out: Path) -> dict[str, dict]:
    return {p.name: json.loads(p.read_text()) for p in sorted(out.glob("*.json"))}


@pytest.fixture(scope="module", autouse=True)
def ray_folder():
    """Every Ray process of these tests (the nodes, the local instance, this driver) shares one token, a
    temporary folder of its own, and PYTHONPATH: this module (the tasks are its functions) and the repository
    (what it imports), whatever the working directory."""
    with ray_environment([HERE, HERE.parents[1]]) as folder:
        yield folder


@pytest.fixture(scope="module")
def cluster(ray_folder):
    """The address of a two-node cluster on this machine (`ray start`, 1 CPU per node)."""
    with local_cluster(2, ray_folder, free_port()) as address:
        yield address


def test_two_ray_nodes_give_the_local_pool_results_in_order(cluster, tmp_path, monkeypatch):
    local = run_tasks(record, tasks(tmp_path / "local"), workers=2)
    done: list[int] = []
    monkeypatch.chdir(tmp_path)  # a relative path means the same to the tasks as to the caller
    on_ray = run_tasks(record, tasks("ray"), 1, on_done=lambda i, r: done.append(i), backend="ray", address=cluster)
    assert on_ray == local == [record((x, str(tmp_path / "serial"), "")) for x in ITEMS]
    files = result_files(tmp_path / "ray")
    assert len(files) == 6 and files == result_files(tmp_path / "local")
    assert sorted(done) == list(ITEMS)
    raylets = {p.read_text() for p in (tmp_path / "ray").glob("*.parent")}
    assert len(raylets) == 2, "the tasks did not run on both nodes"


def test_a_task_whose_worker_is_killed_is_rerun(cluster, tmp_path):
    undisturbed = run_tasks(record, tasks(tmp_path / "undisturbed"), workers=1)
    marker = tmp_path / "killed-once"
    killed = run_tasks(record, tasks(tmp_path / "killed", str(marker)), 1, backend="ray", address=cluster)
    assert marker.exists(), "no worker was killed"
    assert killed == undisturbed
    assert result_files(tmp_path / "killed") == result_files(tmp_path / "undisturbed")


def test_a_task_exception_comes_back_as_itself(cluster):
    with pytest.raises(ValueError, match="item 3 is bad"):
        run_tasks(fail_on_three, ITEMS, 1, backend="ray", address=cluster)


def test_without_an_address_the_sweep_runs_on_a_new_local_ray_instance(tmp_path):
    done: list[int] = []
    on_ray = run_tasks(record, tasks(tmp_path / "ray"), 1, on_done=lambda i, r: done.append(i), backend="ray")
    assert on_ray == run_tasks(record, tasks(tmp_path / "serial"), 1)
    assert result_files(tmp_path / "ray") == result_files(tmp_path / "serial") and sorted(done) == list(ITEMS)


def test_an_address_where_nothing_answers_fails_at_once_unless_nothing_is_left_to_run():
    assert run_tasks(record, [], 1, backend="ray", address=f"127.0.0.1:{free_port()}") == []
    started = time.monotonic()
    with pytest.raises(UsageError, match="nothing answers at --address 127.0.0.1:"):
        run_tasks(record, tasks("unused"), 1, backend="ray", address=f"127.0.0.1:{free_port()}")
    assert time.monotonic() - started < 10


def test_an_address_needs_the_ray_backend_and_ray_needs_its_package(monkeypatch):
    with pytest.raises(UsageError, match="--address .* needs --backend ray"):
        run_tasks(record, tasks("unused"), 1, address="127.0.0.1:6379")
    monkeypatch.setitem(sys.modules, "ray", None)  # as if ray were not installed
    with pytest.raises(UsageError) as err:
        run_tasks(record, tasks("unused"), 1, backend="ray")
    assert str(err.value) == RAY_MISSING
