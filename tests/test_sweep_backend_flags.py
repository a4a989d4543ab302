"""The sweep commands (benchmark premise/context/run, adapt, context weights, train with several runs, the
LunarLander commands with --jobs) take --backend {local,ray} and --address and hand them to runkit.sweep's
runner; --backend ray without the ray package and --address without --backend ray are one-line errors with
exit code 2, before any work."""

import sys

import pytest

from experiments.lunarlander import cli_common
from experiments.lunarlander.__main__ import main as lunarlander
from offroad_sim.cli import adapt, benchmark, context, train
from runkit import sweep

ADDRESS = "10.0.0.1:6379"


class Stop(Exception):
    """Raised by the stand-in runner: the command got as far as starting its sweep."""


@pytest.fixture
def sweeps(monkeypatch) -> list[dict]:
    """The runner's arguments for every sweep a command starts (the runner itself is replaced)."""
    calls: list[dict] = []

    def runner(function, items, workers, on_done=None, backend="local", address=None):
        calls.append({"tasks": len(list(items)), "workers": workers, "backend": backend, "address": address})
        raise Stop

    monkeypatch.setattr(sweep, "run_tasks", runner)  # benchmark.run_units imports it when it runs
    monkeypatch.setattr(cli_common, "run_tasks", runner)
    return calls


@pytest.fixture
def trained_sources(tmp_path):
    """A sources root with a model card for td3 T1: enough for `transitions --tasks T1` to start its sweep."""
    (tmp_path / "sources" / "td3" / "T1").mkdir(parents=True)
    (tmp_path / "sources" / "td3" / "T1" / cli_common.CARD_FILE).write_text("{}")
    return tmp_path / "sources"


@pytest.mark.parametrize("command", [["premise", "--episodes", "1"], ["context", "--seeds", "0"], ["run"]])
def test_benchmark_sweeps_run_on_the_backend_and_address_given(sweeps, tmp_path, command):
    with pytest.raises(Stop):
        benchmark.main([*command, "--out", str(tmp_path), "--backend", "ray", "--address", ADDRESS])
    with pytest.raises(Stop):
        benchmark.main([*command, "--out", str(tmp_path), "--workers", "3"])
    assert [(c["backend"], c["address"]) for c in sweeps] == [("ray", ADDRESS), ("local", None)]
    assert sweeps[1]["workers"] == 3 and sweeps[0]["tasks"] == sweeps[1]["tasks"] > 0


OFFROAD_SWEEPS = {
    "adapt": lambda out, *flags: adapt.main(["--seeds", "0", "1", "--out", str(out / "adapt"), *flags]),
    "context weights": lambda out, *flags: context.main(["weights", "--terrains", "rock", "--frictions", "0.5",
                                                         "--seeds", "0", "1", *flags]),
    "train": lambda out, *flags: train.main(["--terrain", "grass", "--seed", "0", "1", "--out", str(out), *flags]),
}  # fmt: skip


@pytest.mark.parametrize("command", OFFROAD_SWEEPS.values(), ids=OFFROAD_SWEEPS.keys())
def test_offroad_sweeps_run_on_the_backend_and_address_given(sweeps, tmp_path, command):
    with pytest.raises(Stop):
        command(tmp_path / "ray", "--backend", "ray", "--address", ADDRESS)
    with pytest.raises(Stop):
        command(tmp_path / "local", "--workers", "3")
    assert sweeps == [{"tasks": 2, "workers": sweeps[0]["workers"], "backend": "ray", "address": ADDRESS},
                      {"tasks": 2, "workers": 3, "backend": "local", "address": None}]  # fmt: skip


def test_lunarlander_sweeps_run_on_the_backend_and_address_given(sweeps, trained_sources):
    command = ["transitions", "--sources", str(trained_sources), "--tasks", "T1", "--jobs", "2"]
    with pytest.raises(Stop):
        lunarlander([*command, "--backend", "ray", "--address", ADDRESS])
    with pytest.raises(Stop):
        lunarlander(command)
    assert sweeps == [{"tasks": 1, "workers": 2, "backend": "ray", "address": ADDRESS},
                      {"tasks": 1, "workers": 2, "backend": "local", "address": None}]  # fmt: skip


@pytest.mark.parametrize("run", [lambda: benchmark.main(["premise", "--backend", "ray"]),
                                 lambda: adapt.main(["--backend", "ray"]),
                                 lambda: context.main(["weights", "--backend", "ray"]),
                                 lambda: train.main(["--terrain", "grass", "--seed", "0", "1", "--backend", "ray"]),
                                 lambda: lunarlander(["compare", "--backend", "ray"])])  # fmt: skip
def test_backend_ray_without_the_ray_package_is_a_one_line_error(run, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "ray", None)  # as if ray were not installed
    with pytest.raises(SystemExit) as stop:
        run()
    assert stop.value.code == 2
    assert capsys.readouterr().err == "error: --backend ray needs the ray package: pip install -e '.[ray]'\n"


@pytest.mark.parametrize("run", [lambda: benchmark.main(["premise", "--address", ADDRESS]),
                                 lambda: adapt.main(["--address", ADDRESS]),
                                 lambda: context.main(["weights", "--address", ADDRESS]),
                                 lambda: train.main(["--terrain", "grass", "--seed", "0", "1", "--address", ADDRESS]),
                                 lambda: lunarlander(["compare", "--address", ADDRESS])])  # fmt: skip
def test_an_address_without_backend_ray_is_a_one_line_error(run, sweeps, capsys):
    with pytest.raises(SystemExit) as stop:
        run()
    assert stop.value.code == 2
    assert capsys.readouterr().err == "error: --address is the Ray cluster's address: it needs --backend ray\n"
    assert not sweeps  # before any work
