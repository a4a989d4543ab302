"""runkit: one-line argparse errors, number types, path checks that create nothing, atomic writes."""

from __future__ import annotations

import argparse
import os
import stat
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from runkit.atomic import atomic_write
from runkit.cli import (
    INPUT_ERRORS,
    ArgumentParser,
    check_input_dir,
    check_input_file,
    check_output_dir,
    check_output_file,
    finite_float,
    float_range,
    nonnegative_float,
    nonnegative_int,
    positive_float,
    positive_int,
)
from runkit.errors import UsageError, fail
from runkit.locking import claim, compute_once, exclusive_lock, lock_file_for
from runkit.sweep import run_shared_tasks


def test_fail_prints_one_line_and_exits_2(capsys):
    with pytest.raises(SystemExit) as info:
        fail("bad\n  thing")
    assert info.value.code == 2 and capsys.readouterr().err == "error: bad thing\n"


def parse_error(parser: argparse.ArgumentParser, argv: list[str], capsys) -> str:
    with pytest.raises(SystemExit) as info:
        parser.parse_args(argv)
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "usage:" not in err, err
    return err.strip()


def test_parser_errors_are_one_line_and_name_the_flag(capsys):
    parser = ArgumentParser(prog="tool")
    parser.add_argument("--episodes", type=positive_int, default=20, help="episodes")
    parser.add_argument("--mode", choices=["a", "b"], default="a")
    sub = parser.add_subparsers(dest="command")
    sub.add_parser("run").add_argument("--rate", type=positive_float, required=True)
    assert parse_error(parser, ["--episodes", "nan"], capsys) == (
        "error: argument --episodes: expected a positive integer, got 'nan'"
    )
    assert parse_error(parser, ["--mode", "c"], capsys).startswith("error: argument --mode: invalid choice")
    assert parse_error(parser, ["--bogus"], capsys) == "error: unrecognized arguments: --bogus"
    assert parse_error(parser, ["run", "--rate", "inf"], capsys) == (
        "error: argument --rate: expected a finite number > 0, got 'inf'"
    )
    assert parse_error(parser, ["run"], capsys) == "error: the following arguments are required: --rate"


def test_a_check_of_several_arguments_runs_after_parsing_also_in_a_subparser(capsys):
    def low_below_high(args: argparse.Namespace) -> None:
        if args.low >= args.high:
            raise UsageError(f"--low ({args.low}) must be below --high ({args.high})")

    parser = ArgumentParser(prog="tool")
    run = parser.add_subparsers(dest="command").add_parser("run")
    run.add_argument("--low", type=int, default=0)
    run.add_argument("--high", type=int, default=10)
    run.add_check(low_below_high)
    assert parse_error(parser, ["run", "--high", "-1"], capsys) == "error: --low (0) must be below --high (-1)"
    assert vars(parser.parse_args(["run", "--high", "5", "--low", "4"])) == {"command": "run", "low": 4, "high": 5}


def test_help_shows_informative_defaults_only():
    parser = ArgumentParser(prog="tool", description="line one\n  kept as written")
    parser.add_argument("--episodes", type=positive_int, default=20, help="episodes")
    parser.add_argument("--out", default=None, help="output")
    parser.add_argument("--force", action="store_true", help="overwrite")
    parser.add_argument("--k", type=int, default=3, help="neighbours (default 3 for speed)")
    text = parser.format_help()
    assert "episodes (default: 20)" in text and "  kept as written" in text
    assert "output (default" not in text and "overwrite (default" not in text
    assert "(default: 3)" not in text


def test_help_of_every_parser_and_subparser_ends_with_the_input_errors_epilog():
    parser = ArgumentParser(prog="tool")
    sub = parser.add_subparsers(dest="command").add_parser("run")
    for text in (parser.format_help(), sub.format_help()):
        assert " ".join(text.split()).endswith(" ".join(INPUT_ERRORS.split()))
    assert ArgumentParser(prog="tool", epilog="own").format_help().rstrip().endswith("own")


def test_help_shows_defaults_as_typed_and_abbreviated_flags_are_refused(capsys, monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    parser = ArgumentParser(prog="tool")
    parser.add_argument("--episodes", type=positive_int, default=20, help="episodes")
    parser.add_argument("--sources", nargs="+", type=Path, default=[tmp_path / "policies" / "a", Path("/elsewhere")],
                        help="sources")  # fmt: skip
    parser.add_argument("--frictions", nargs="+", type=float, default=[0.2, 0.4], help="frictions")
    text = " ".join(parser.format_help().split())
    assert "(default: policies/a /elsewhere)" in text and "(default: 0.2 0.4)" in text and "PosixPath" not in text
    assert parse_error(parser, ["--episode", "2"], capsys) == "error: unrecognized arguments: --episode 2"
    assert parser.parse_args(["--episodes", "2"]).episodes == 2


@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs Linux's /proc and /sys")
@pytest.mark.parametrize("check", [lambda: check_output_dir("/proc/x", "--out", force=False),
                                   lambda: check_output_file("/sys/foo.png", "--frame", force=True),
                                   lambda: check_output_file("/proc/x/y.json", "--json", force=False)])  # fmt: skip
def test_a_folder_where_nothing_can_be_created_is_refused_also_for_root(check):
    with pytest.raises(UsageError, match="not writable"):
        check()


@pytest.mark.parametrize(
    "kind, good, bad",
    [
        (positive_int, {"1": 1, " 7 ": 7}, ["0", "-1", "nan", "1.5", "x", ""]),
        (nonnegative_int, {"0": 0, "3": 3}, ["-1", "inf", "2.0"]),
        (positive_float, {"0.5": 0.5, "1e3": 1000.0}, ["0", "-0.1", "nan", "inf", "-inf", "x"]),
        (nonnegative_float, {"0": 0.0, "2": 2.0}, ["-1e-9", "nan", "inf"]),
        (finite_float, {"-3": -3.0, "0": 0.0}, ["nan", "inf", "-inf", "1e999", "x"]),
        (float_range(0, 2, include_low=False), {"2": 2.0, "0.01": 0.01}, ["0", "2.01", "nan", "-1"]),
        (float_range(0.05, 2), {"0.05": 0.05, "2": 2.0}, ["0.049", "inf"]),
        (float_range(0, 1, include_high=False), {"0": 0.0}, ["1"]),
    ],
)
def test_number_types(kind, good, bad):
    for text, value in good.items():
        assert kind(text) == value
    for text in bad:
        with pytest.raises(argparse.ArgumentTypeError, match=f"got {text!r}"):
            kind(text)


def test_float_range_states_the_range():
    with pytest.raises(argparse.ArgumentTypeError, match=r"expected a number in \(0, 2\], got '3'"):
        float_range(0, 2, include_low=False)("3")
    with pytest.raises(argparse.ArgumentTypeError, match=r"in \[0.05, 2\]"):
        float_range(0.05, 2)("nan")
    with pytest.raises(ValueError):
        float_range(2, 1)


def listing(root) -> list[str]:
    return sorted(str(p.relative_to(root)) for p in root.rglob("*"))


def test_input_checks(tmp_path):
    (tmp_path / "f.txt").write_text("x")
    assert check_input_file(tmp_path / "f.txt", "--x") == tmp_path / "f.txt"
    assert check_input_dir(tmp_path, "--x") == tmp_path
    for check, path, message in (
        (check_input_file, tmp_path / "no", "--x .*no: no such file"),
        (check_input_file, tmp_path, "is a folder, expected a file"),
        (check_input_dir, tmp_path / "no", "no such folder"),
        (check_input_dir, tmp_path / "f.txt", "is a file, expected a folder"),
    ):
        with pytest.raises(UsageError, match=message):
            check(path, "--x")


def test_output_file_checks_create_nothing(tmp_path):
    (tmp_path / "old.json").write_text("{}")
    (tmp_path / "notes.txt").write_text("x")
    before = listing(tmp_path)
    assert check_output_file(tmp_path / "a" / "b" / "new.json", "--json", False) == tmp_path / "a" / "b" / "new.json"
    assert check_output_file(tmp_path / "old.json", "--json", True) == tmp_path / "old.json"
    for path, suffixes, message in (
        (tmp_path / "old.json", (), "--json .*old.json already exists; pass --force to overwrite it"),
        (tmp_path, (), "is a folder, expected a file name"),
        (tmp_path / "notes.txt" / "x.json", (), "notes.txt is a file, not a folder"),
        (tmp_path / "x.txt", (".glb", ".obj"), "expected a file name ending in one of .glb, .obj"),
        (tmp_path / "x.txt", (".rrd",), "expected a file name ending in .rrd"),
    ):
        with pytest.raises(UsageError, match=message):
            check_output_file(path, "--json", False, suffixes)
    assert listing(tmp_path) == before


def test_output_dir_checks_create_nothing(tmp_path):
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "keep").write_text("x")
    (tmp_path / "empty").mkdir()
    (tmp_path / "notes.txt").write_text("x")
    before = listing(tmp_path)
    for path in (tmp_path / "new" / "deeper", tmp_path / "empty"):
        assert check_output_dir(path, "--out", False) == path
    assert check_output_dir(tmp_path / "full", "--out", True) == tmp_path / "full"
    with pytest.raises(UsageError, match="not empty; pass --force to overwrite it or --resume to continue it$"):
        check_output_dir(tmp_path / "full", "--out", False, hint="or --resume to continue it")
    with pytest.raises(UsageError, match="is a file, expected a folder"):
        check_output_dir(tmp_path / "notes.txt", "--out", True)
    with pytest.raises(UsageError, match="notes.txt is a file, not a folder"):
        check_output_dir(tmp_path / "notes.txt" / "run", "--out", True)
    assert listing(tmp_path) == before


@pytest.mark.skipif(os.geteuid() == 0, reason="permission bits do not bind root (tests/reliability covers it)")
def test_unwritable_folders_are_refused(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(stat.S_IRUSR | stat.S_IXUSR)
    try:
        with pytest.raises(UsageError, match="cannot create it, folder .*ro is not writable"):
            check_output_file(ro / "a" / "x.json", "--json", False)
        with pytest.raises(UsageError, match="folder is not writable"):
            check_output_dir(ro, "--out", True)
    finally:
        ro.chmod(stat.S_IRWXU)


def test_atomic_write_replaces_whole_or_not_at_all(tmp_path):
    path = tmp_path / "sub" / "f.bin"
    atomic_write(path, lambda f: f.write(b"one"))
    assert path.read_bytes() == b"one"

    def broken(f):
        f.write(b"partial")
        raise RuntimeError("disk full")

    with pytest.raises(RuntimeError):
        atomic_write(path, broken)
    assert path.read_bytes() == b"one" and sorted(p.name for p in path.parent.iterdir()) == ["f.bin"]


def _lock_holder(lock: Path, held: Path) -> subprocess.Popen[bytes]:
    """A child process that takes `lock`, then touches `held` and sleeps until killed."""
    code = (
        "import sys, time, pathlib; from runkit.locking import exclusive_lock\n"
        "with exclusive_lock(sys.argv[1]):\n"
        "    pathlib.Path(sys.argv[2]).touch(); time.sleep(600)\n"
    )
    child = subprocess.Popen([sys.executable, "-c", code, str(lock), str(held)], cwd=Path(__file__).parents[2])
    for _ in range(1200):
        if held.exists() or child.poll() is not None:
            break
        time.sleep(0.05)
    if not held.exists():
        child.kill()
        raise AssertionError(f"the child never took the lock (exit code {child.wait()})")
    return child


def test_exclusive_lock_excludes_other_processes_until_its_holder_ends_even_when_killed(tmp_path):
    lock = tmp_path / "sub" / ".study.lock"
    child = _lock_holder(lock, tmp_path / "held")
    try:
        with pytest.raises(BlockingIOError), exclusive_lock(lock, blocking=False):
            pass
    finally:
        child.kill()  # SIGKILL: no clean-up code runs in the holder
        child.wait()
    with exclusive_lock(lock, blocking=False) as path:  # the kernel released it with the dead process
        assert path == lock
        with pytest.raises(BlockingIOError), exclusive_lock(lock, blocking=False):
            pass  # a second take in the same process waits its turn too
    assert lock.is_file()  # the lock file stays: removing it would let two holders lock different files


def test_claim_without_waiting_passes_a_lock_another_process_holds(tmp_path):
    lock = lock_file_for(tmp_path / "results" / "seed0.json")
    assert lock == tmp_path / "results" / ".seed0.json.lock"
    child = _lock_holder(lock, tmp_path / "held")
    try:
        with claim(lock, wait=False) as held:
            assert held is False
    finally:
        child.kill()
        child.wait()
    with claim(lock, wait=False) as held:
        assert held is True
        with claim(lock, wait=False) as again:
            assert again is False  # a second take in the same process passes too


def _claimed_square(item: tuple[Path, int], wait: bool) -> int | None:
    """A shared task: x squared, written to FOLDER/x.txt by one process only; None when another holds it."""
    folder, x = item
    out = folder / f"{x}.txt"

    def make() -> int:
        out.write_text(str(x * x))
        return x * x

    return compute_once(out, wait, lambda: int(out.read_text()) if out.is_file() else None, make)


@pytest.mark.parametrize(("holder_writes", "workers"), [(True, 1), (False, 1), (True, 2)])
def test_shared_tasks_compute_what_no_other_call_holds_then_wait_for_the_rest(tmp_path, holder_writes, workers):
    """Another process holds task 2's claim: tasks 1 and 3 are computed without waiting for it; task 2 is then
    read from what the holder wrote, or computed here when the holder died without writing it. With 2 workers
    the tasks run in spawned processes (the task function is pickled with its `wait` argument)."""
    child = _lock_holder(lock_file_for(tmp_path / "2.txt"), tmp_path / "held")
    done_before_release = []

    def release() -> None:  # the other call: it finishes once this call has done what it could
        deadline = time.monotonic() + 120
        while not all((tmp_path / f"{x}.txt").exists() for x in (1, 3)) and time.monotonic() < deadline:
            time.sleep(0.02)
        done_before_release.extend(sorted(p.name for p in tmp_path.glob("[0-9].txt")))
        if holder_writes:
            (tmp_path / "2.txt").write_text("-4")  # the other call's result, distinguishable from this call's
        child.kill()
        child.wait()

    releaser = threading.Thread(target=release)
    releaser.start()
    try:
        results = run_shared_tasks(_claimed_square, [(tmp_path, x) for x in (1, 2, 3)], workers=workers)
    finally:
        releaser.join()
    assert done_before_release == ["1.txt", "3.txt"]
    assert results == [1, -4 if holder_writes else 4, 9]


def test_a_waiting_take_announces_itself_only_when_it_has_to_wait(tmp_path):
    lock = tmp_path / ".study.lock"
    announced = []
    with exclusive_lock(lock, on_wait=lambda: announced.append("free")):
        pass
    assert announced == []
    child = _lock_holder(lock, tmp_path / "held")

    def holder_ends() -> None:  # called while the take waits: the holder goes, so the take gets the lock
        announced.append("held")
        child.kill()

    try:
        with exclusive_lock(lock, on_wait=holder_ends) as path:
            assert path == lock
    finally:
        child.kill()
        child.wait()
    assert announced == ["held"]


def test_a_recorded_path_is_relative_to_the_repository_inside_it_and_absolute_outside(tmp_path):
    from runkit.provenance import REPO_DIR, repo_relative

    assert repo_relative(REPO_DIR / "policies" / "grass") == "policies/grass"
    assert repo_relative(tmp_path / "x") == str((tmp_path / "x").resolve())


def test_strict_json_writes_null_for_nan_and_infinities(tmp_path):
    import json
    import math

    from runkit.runs import write_strict_json

    data = {"mean": math.nan, "rows": [1.5, math.inf, (-math.inf, 2)], "nested": {"x": {"y": math.nan}}, "n": 3}
    write_strict_json(tmp_path / "a.json", data)
    text = (tmp_path / "a.json").read_text()
    assert "NaN" not in text and "Infinity" not in text
    assert json.loads(text) == {"mean": None, "rows": [1.5, None, [None, 2]], "nested": {"x": {"y": None}}, "n": 3}


def test_ppo_hyperparameters_give_sb3_keyword_arguments_without_the_policys_spread():
    from runkit.ppo import PPOHyperparameters

    kwargs = PPOHyperparameters(batch_size=64).sb3_kwargs()
    assert kwargs["batch_size"] == 64 and "log_std_init" not in kwargs and len(kwargs) == 8


def test_ppo_hyperparameters_refuse_an_unchosen_batch_size():
    from runkit.ppo import PPOHyperparameters

    with pytest.raises(ValueError, match="batch_size is None"):
        PPOHyperparameters().sb3_kwargs()


def test_strict_json_turns_numpy_numbers_into_python_ones(tmp_path):
    import json

    import numpy as np

    from runkit.runs import write_strict_json

    write_strict_json(tmp_path / "n.json", {"f": np.float32("nan"), "g": np.float64(0.5), "i": np.int64(3)})
    assert json.loads((tmp_path / "n.json").read_text()) == {"f": None, "g": 0.5, "i": 3}


def test_a_folder_whose_archive_holds_units_not_on_disk_is_refused_until_unpacked(tmp_path):
    import tarfile

    from runkit.errors import UsageError
    from runkit.runs import UNITS_ARCHIVE, check_unpacked

    check_unpacked(tmp_path)  # no archive: nothing to unpack
    unit = tmp_path / "rock" / "parts" / "seed0" / "CARoL.json"
    unit.parent.mkdir(parents=True)
    unit.write_text("{}")
    with tarfile.open(tmp_path / UNITS_ARCHIVE, "w:gz") as packed:
        packed.add(tmp_path / "rock", arcname="rock")
    check_unpacked(tmp_path)  # every unit on disk
    unit.unlink()
    with pytest.raises(UsageError, match=f"1 of its unit files are not unpacked.*tar xzf .*{UNITS_ARCHIVE} -C"):
        check_unpacked(tmp_path)
    with tarfile.open(tmp_path / UNITS_ARCHIVE) as packed:
        packed.extractall(tmp_path, filter="data")
    check_unpacked(tmp_path)


def test_an_archive_in_a_subfolder_is_read_relative_to_that_subfolder(tmp_path):
    import tarfile

    from runkit.errors import UsageError
    from runkit.runs import UNITS_ARCHIVE, check_unpacked

    unit = tmp_path / "rock" / "sources0" / "parts" / "seed0" / "CARoL.json"
    unit.parent.mkdir(parents=True)
    unit.write_text("{}")
    with tarfile.open(tmp_path / "rock" / UNITS_ARCHIVE, "w:gz") as packed:
        packed.add(tmp_path / "rock" / "sources0", arcname="sources0")
    check_unpacked(tmp_path)  # every unit on disk
    unit.unlink()
    with pytest.raises(UsageError, match=f"1 of its unit files.*tar xzf .*rock/{UNITS_ARCHIVE} -C .*rock$"):
        check_unpacked(tmp_path)
