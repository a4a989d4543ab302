"""What a new user meets on a first run of the off-road commands: abbreviated flags refused, defaults shown as
typed, errors in the user's terms before any work, strict JSON and one eval.csv row per evaluation."""

import csv
import json
import math
from pathlib import Path

import pytest

from offroad_sim.cli import adapt, evaluate, train, view
from offroad_sim.constants import POLICIES_DIR

REPO = Path(__file__).resolve().parents[2]
LINUX_PSEUDO_FS = pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs Linux's /proc and /sys")


def refused(main, argv: list[str], capsys) -> str:
    """The one-line error `main(argv)` exits with (code 2, no traceback); nothing printed on stdout."""
    with pytest.raises(SystemExit) as stop:
        main(argv)
    out, err = capsys.readouterr()
    assert stop.value.code == 2 and len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    assert out == ""
    return err.strip()


def snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


def test_an_abbreviated_flag_is_refused(capsys):
    err = refused(evaluate.main, ["--policy", "scripted", "--terrain", "grass", "--episode", "2"], capsys)
    assert err == "error: unrecognized arguments: --episode 2"
    assert "--time" in refused(train.main, ["--terrain", "grass", "--time", "10"], capsys)


def test_help_shows_the_default_sources_as_a_user_types_them(monkeypatch):
    monkeypatch.chdir(REPO)
    text = " ".join(adapt.build_parser().format_help().split())
    assert "(default: policies/concrete policies/grass)" in text and "PosixPath" not in text


@pytest.mark.parametrize(
    "main, recorded, expected",
    [
        (train.main, "python -m offroad_sim.adapt --target rock", "this is an adapt run: use python -m "
                                                                  "offroad_sim.adapt --resume"),
        (adapt.main, "python -m offroad_sim.train --terrain grass", "this is a train run: use python -m "
                                                                    "offroad_sim.train --resume"),
    ],
)  # fmt: skip
def test_resume_of_another_commands_run_names_the_command_that_resumes_it(tmp_path, capsys, main, recorded,
                                                                          expected):  # fmt: skip
    run = tmp_path / "run"
    (run / "parts").mkdir(parents=True)
    (run / "config.json").write_text(json.dumps({"command": recorded, "args": {}, "config": {}}))
    before = snapshot(run)
    err = refused(main, ["--resume", str(run)], capsys)
    assert expected in err and str(run) in err
    assert snapshot(run) == before


def test_a_lunarlander_td3_policy_given_to_evaluate_says_what_was_expected_and_what_came(capsys):
    policy = POLICIES_DIR / "lunarlander" / "td3" / "T1"
    if not (policy / "model.zip").is_file():
        pytest.skip("the shipped LunarLander TD3 source is absent")
    err = refused(evaluate.main, ["--policy", str(policy), "--terrain", "rock", "--no-progress"], capsys)
    assert "expects a PPO policy for OffroadNav" in err and "got a TD3 policy" in err
    assert "observations (8,)" in err and "experiments.lunarlander" in err


@LINUX_PSEUDO_FS
@pytest.mark.parametrize(
    "main, argv",
    [
        (train.main, ["--terrain", "grass", "--out", "/proc/x"]),
        (view.main, ["--policy", "scripted", "--terrain", "rock", "--episodes", "1", "--frame", "/sys/foo.png"]),
        (evaluate.main, ["--policy", "scripted", "--terrain", "rock", "--rerun", "/proc/x.rrd"]),
    ],
)
def test_an_output_where_nothing_can_be_written_is_refused_before_any_work(capsys, main, argv):
    assert "not writable" in refused(main, argv, capsys)


def test_a_tiny_train_run_writes_strict_json_one_eval_row_per_evaluation_and_real_times(tmp_path, capsys):
    run = tmp_path / "run"
    train.main(["--terrain", "grass", "--n-envs", "1", "--timesteps", "2048", "--eval-every", "1024",
                "--eval-episodes", "1", "--checkpoint-every", "1024", "--no-progress", "--out", str(run)])  # fmt: skip
    out = capsys.readouterr().out

    def no_bare_constants(name: str) -> None:
        raise AssertionError(f"summary.json holds a bare {name}")

    summary = json.loads((run / "summary.json").read_text(), parse_constant=no_bare_constants)
    assert summary["timesteps"] == 2048 and summary["final_eval"]["timesteps"] == 2048
    rows = list(csv.DictReader(open(run / "eval.csv")))
    assert [int(r["timesteps"]) for r in rows] == [1024, 2048]  # the periodic evaluations, once each
    lines = [line for line in out.splitlines() if "eval @" in line]
    assert len(lines) == 3 and "final eval @ 2048" in lines[-1]  # two periodic, one of the final model
    for line, value in zip(lines, [*(float(r["time_mean"]) for r in rows), summary["final_eval"]["time_mean"]],
                           strict=True):  # fmt: skip
        assert "nan" not in line
        missing = value is None or math.isnan(value)
        assert ("no successes" in line) if missing else (f"time to goal {value:.1f} s" in line)
