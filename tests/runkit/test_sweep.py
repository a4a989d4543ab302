"""The sweep runner: the same results in worker processes as in this one, in the order of the items."""

import os

from runkit.sweep import run_tasks


def square_and_pid(x: int) -> tuple[int, int]:
    return x * x, os.getpid()


def test_workers_give_the_serial_results_in_order_and_report_each_task():
    done: list[int] = []
    serial = run_tasks(square_and_pid, range(6), workers=1)
    parallel = run_tasks(square_and_pid, range(6), workers=2, on_done=lambda i, r: done.append(i))
    assert [r[0] for r in parallel] == [r[0] for r in serial] == [x * x for x in range(6)]
    assert sorted(done) == list(range(6))
    assert {r[1] for r in serial} == {os.getpid()} and os.getpid() not in {r[1] for r in parallel}


def test_the_pool_shuts_down_cleanly_every_time():
    """A finished sweep leaves no worker behind and returns at once (workers that ignore SIGTERM
    would hang the pool's shutdown at random)."""
    import multiprocessing as mp

    for _ in range(5):
        assert [r[0] for r in run_tasks(square_and_pid, range(4), workers=2)] == [0, 1, 4, 9]
        assert mp.active_children() == []
