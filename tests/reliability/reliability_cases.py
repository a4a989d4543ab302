"""The one list of bad-input cases: docs/reliability.md is generated from it and test_reliability.py runs it.

A CLI case runs `python -m ...` as a process of its own (forked by launcher.py, which has the heavy
libraries imported; a test checks it gives what a fresh interpreter gives) with the sandbox as its working
directory (paths in the command are relative to it) and must exit with code 2, print exactly one stderr
line equal to the message (or starting with it, for `prefix=True`) and no traceback, and leave every
pre-existing file in the sandbox bitwise unchanged, with nothing created. A Python case executes its code
in-process (same sandbox as the working directory) and must raise the named exception with that message.

Adding a case is one line: append `cli(...)` or `py(...)` to CASES. Regenerate the docs with
`python tests/reliability/make_table.py` (the test fails while docs/reliability.md differs).
"""

from __future__ import annotations

import hashlib
import json
import shlex
import shutil
import zipfile
from dataclasses import dataclass
from pathlib import Path

from terrains import PRESETS

REPO = Path(__file__).resolve().parents[2]
DOC = REPO / "docs" / "reliability.md"
SOURCE = REPO / "policies" / "grass"  # an off-road source (PPO model.zip + 23-d transition.pt)
LANDER = REPO / "policies" / "lunarlander" / "td3"  # the LunarLander TD3 sources T1..T4 (8-d transition.pt)

PRESET_NAMES = ", ".join(PRESETS)
"""The terrain presets as the CLIs list them in an unknown-terrain error."""
PRESET_CHOICES = ", ".join(repr(name) for name in PRESETS)
"""The same as argparse lists `choices`."""


@dataclass(frozen=True)
class Case:
    """One bad input. `command` is a shell-style command line (CLI) or Python code (`python=True`)."""

    command: str
    message: str
    exception: str = ""  # Python cases: the exception's class name
    prefix: bool = False  # the message is a prefix of the actual one (long library messages)

    @property
    def python(self) -> bool:
        return bool(self.exception)

    @property
    def argv(self) -> list[str]:
        return shlex.split(self.command)

    @property
    def id(self) -> str:
        return self.command.removeprefix("python -m ")


def cli(command: str, message: str, prefix: bool = False) -> Case:
    return Case(command, message, prefix=prefix)


def py(code: str, exception: str, message: str, prefix: bool = False) -> Case:
    return Case(code, message, exception=exception, prefix=prefix)


E = "python -m offroad_sim.evaluate --policy scripted --terrain rock"
V = "python -m offroad_sim.view --policy scripted --terrain rock"
X = "python -m terrains.export --terrain rock"
CW = "python -m offroad_sim.context weights"
ENC = "python -m offroad_sim.encoder"
LL = "python -m experiments.lunarlander"
MAKE = 'gymnasium.make("offroad_sim/OffroadNav-v0"'

CASES: list[Case] = [
    # ---- offroad_sim.train (the lead's checks: argparse types + run-folder checks)
    cli(
        "python -m offroad_sim.train --terrain lava",
        f"error: argument --terrain: invalid choice: 'lava' (choose from {PRESET_CHOICES})",
    ),
    cli(
        "python -m offroad_sim.train --terrain grass --timesteps nan",
        "error: argument --timesteps: expected a positive integer, got 'nan'",
    ),
    cli(
        "python -m offroad_sim.train --terrain grass --friction nan",
        "error: argument --friction: expected a number in [0.05, 2], got 'nan'",
    ),
    cli(
        "python -m offroad_sim.train --terrain grass --out notes.txt",
        "error: --out notes.txt: is a file, expected a folder",
    ),
    cli(
        "python -m offroad_sim.train --terrain grass --out ro/run",
        "error: --out ro/run: cannot create it, folder ro is not writable",
    ),
    cli(
        "python -m offroad_sim.train --terrain grass --rerun existing.rrd",
        "error: --rerun existing.rrd already exists; pass --force to overwrite it",
    ),
    cli(
        "python -m offroad_sim.train --terrain grass --export full",
        "error: --export full already exists and is not empty; pass --force to overwrite it",
    ),
    cli(
        "python -m offroad_sim.train --timesteps 1000",
        "error: --terrain is required (or --resume RUN to continue a run)",
    ),
    cli(
        "python -m offroad_sim.train --terrain grass --n-envs 1 --batch-size 4096",
        "error: --batch-size 4096 must lie in [2, 1024] (n_steps 1024 x 1 env processes per PPO iteration)",
    ),
    cli(
        "python -m offroad_sim.train --terrain grass --out trainrun",
        "error: --out trainrun already exists and is not empty; pass --force to overwrite it "
        "(or continue it with --resume trainrun)",
    ),
    cli("python -m offroad_sim.train --resume nowhere", "error: --resume nowhere: no such folder"),
    cli("python -m offroad_sim.train --resume notes.txt", "error: --resume notes.txt: is a file, expected a folder"),
    cli(
        "python -m offroad_sim.train --resume full",
        "error: cannot resume full: unreadable config.json (FileNotFoundError: [Errno 2] No such file or directory: "
        "'full/config.json')",
    ),
    cli(
        "python -m offroad_sim.train --resume trainrun --terrain concrete",
        "error: --terrain concrete differs from the run's grass (trainrun/config.json); a resumed run keeps it",
    ),
    cli(
        "python -m offroad_sim.train --resume trainrun --n-envs 3",
        "error: --n-envs 3 differs from the run's 2 (trainrun/config.json); a resumed run keeps it",
    ),
    cli(
        "python -m offroad_sim.train --resume trainrun --out full",
        "error: --out full differs from the resumed run's folder trainrun; a run resumes in place",
    ),
    cli(
        "python -m offroad_sim.train --resume trainrun",
        "error: cannot resume from trainrun/checkpoints/latest.zip: not a resumable checkpoint (KeyError); "
        "it still loads as a model with PPO.load",
    ),
    # ---- offroad_sim.adapt
    cli(
        "python -m offroad_sim.adapt --target moon",
        f"error: argument --target: invalid choice: 'moon' (choose from {PRESET_CHOICES})",
    ),
    cli("python -m offroad_sim.adapt --seeds x", "error: argument --seeds: expected a non-negative integer, got 'x'"),
    cli("python -m offroad_sim.adapt --seeds 1 1", "error: --seeds repeats a seed: [1, 1]"),
    cli(
        "python -m offroad_sim.adapt --context-trials 40 --context-max-trials 20",
        "error: --context-max-trials 20 is below --context-trials 40",
    ),
    cli(f"{CW} --width 2", "error: argument --width: expected a number in [0, 1], got '2'"),
    cli(
        "python -m offroad_sim.adapt --temperature nan",
        "error: argument --temperature: expected a finite number > 0, got 'nan'",
    ),
    cli(
        "python -m offroad_sim.adapt --rerun existing.rrd",
        "error: --rerun existing.rrd already exists; pass --force to overwrite it",
    ),
    cli(
        "python -m offroad_sim.adapt --out adaptrun",
        "error: --out adaptrun already exists and is not empty; pass --force to overwrite it "
        "(or continue it with --resume adaptrun)",
    ),
    cli("python -m offroad_sim.adapt --resume notes.txt", "error: --resume notes.txt: is a file, expected a folder"),
    cli(
        "python -m offroad_sim.adapt --resume adaptrun --target grass",
        "error: --target grass differs from the run's rock (adaptrun/config.json); a resumed run keeps its settings",
    ),
    cli(
        "python -m offroad_sim.adapt --resume adaptrun --out full",
        "error: --out full differs from the resumed run adaptrun; a run resumes in place",
    ),
    cli(
        "python -m offroad_sim.adapt --resume adaptold",
        "error: cannot resume adaptold: its config.json records no command-line arguments (a run started from Python: "
        "offroad_sim.adaptation.run.adapt(..., resume=True) continues it)",
    ),
    cli(
        "python -m offroad_sim.adapt --sources mixed",
        "error: mixed/transition.pt: transition model takes obs dim 8, action dim 2; the env has obs 23, action 2",
    ),
    # ---- offroad_sim.benchmark
    cli(
        "python -m offroad_sim.benchmark run --workers 0",
        "error: argument --workers: expected a positive integer, got '0'",
    ),
    cli(
        "python -m offroad_sim.benchmark run --targets moon",
        "error: argument --targets: invalid choice: 'moon' (choose from 'rock-field', 'rock-0.45', 'rock-0.55', "
        "'rock-0.60', 'rock-0.65', 'rock-0.70', 'rock-0.85')",
    ),
    cli(
        "python -m offroad_sim.benchmark context --frictions nan",
        "error: argument --frictions: expected a number in [0.05, 2], got 'nan'",
    ),
    cli(
        "python -m offroad_sim.benchmark context --seeds x",
        "error: argument --seeds: expected a non-negative integer, got 'x'",
    ),
    cli(
        "python -m offroad_sim.benchmark premise --sources notes.txt",
        "error: --sources notes.txt: is a file, expected a folder",
    ),
    cli(
        "python -m offroad_sim.benchmark report --markdown existing.json",
        "error: --markdown existing.json already exists; pass --force to overwrite it",
    ),
    # ---- offroad_sim.context fit
    cli(
        "python -m offroad_sim.context fit --source lava",
        f"error: unknown source 'lava'; choose one of: {PRESET_NAMES}",
    ),
    cli(
        "python -m offroad_sim.context fit --source grass --episodes 0",
        "error: argument --episodes: expected a positive integer, got '0'",
    ),
    cli("python -m offroad_sim.context fit --source grass --policy nowhere", "error: --policy nowhere: no such folder"),
    cli(
        "python -m offroad_sim.context fit --source grass --policy notes.txt",
        "error: --policy notes.txt: is a file, expected a folder",
    ),
    cli(
        "python -m offroad_sim.context fit --source grass --policy grass",
        "error: --out grass/transition.pt already exists; pass --force to overwrite it",
    ),
    # ---- offroad_sim.context weights
    cli(f"{CW} --temperature inf", "error: argument --temperature: expected a finite number > 0, got 'inf'"),
    cli(f"{CW} --frictions 0.4 nan", "error: argument --frictions: expected a number in [0.05, 2], got 'nan'"),
    cli(f"{CW} --trials -1", "error: argument --trials: expected a positive integer, got '-1'"),
    cli(f"{CW} --terrains lava", f"error: unknown terrain 'lava'; choose one of: {PRESET_NAMES}"),
    cli(f"{CW} --sources nowhere", "error: --sources nowhere: no such folder"),
    cli(
        f"{CW} --sources full",
        "error: --sources full: no model.zip (a source folder holds model.zip and transition.pt)",
    ),
    cli(
        f"{CW} --sources grass --json existing.json",
        "error: --json existing.json already exists; pass --force to overwrite it",
    ),
    cli(
        f"{CW} --sources grass --json ro/w.json", "error: --json ro/w.json: cannot create it, folder ro is not writable"
    ),
    cli(
        f"{CW} --sources grass --json notes.txt/w.json",
        "error: --json notes.txt/w.json: notes.txt is a file, not a folder",
    ),
    cli(
        f"{CW} --sources grass mixed",
        "error: mixed/transition.pt: transition model takes obs dim 8, action dim 2; the env has obs 23, action 2",
    ),
    cli(
        f"{CW} --sources corrupt_zip",
        "error: cannot load PPO model from corrupt_zip/model.zip: No data found in the saved file",
    ),
    cli(
        f"{CW} --sources corrupt_pt",
        "error: cannot load transition model from corrupt_pt/transition.pt: PytorchStreamReader failed reading zip "
        "archive: failed finding central directory.",
        prefix=True,
    ),
    # ---- offroad_sim.evaluate
    cli(f"{E} --episodes nan", "error: argument --episodes: expected a positive integer, got 'nan'"),
    cli(f"{E} --episodes 0", "error: argument --episodes: expected a positive integer, got '0'"),
    cli(f"{E} --seed-offset -1", "error: argument --seed-offset: expected a non-negative integer, got '-1'"),
    cli(f"{E} --friction nan", "error: argument --friction: expected a number in [0.05, 2], got 'nan'"),
    cli(f"{E} --friction 5", "error: argument --friction: expected a number in [0.05, 2], got '5'"),
    cli(f"{E} --mesh-cell -1", "error: argument --mesh-cell: expected a finite number > 0, got '-1'"),
    cli(
        "python -m offroad_sim.evaluate --policy scripted --terrain mud",
        f"error: unknown terrain 'mud'; choose one of: {PRESET_NAMES}",
    ),
    cli(
        "python -m offroad_sim.evaluate --policy nowhere --terrain rock",
        "error: cannot read policy nowhere: no such file nowhere (give a source folder with model.zip, a .zip, "
        "or 'scripted')",
    ),
    cli(
        "python -m offroad_sim.evaluate --policy notes.txt --terrain rock",
        "error: cannot read policy notes.txt: notes.txt is not an SB3 zip",
    ),
    cli(
        "python -m offroad_sim.evaluate --policy corrupt_zip --terrain rock",
        "error: cannot load policy corrupt_zip/model.zip: AssertionError: No data found in the saved file",
    ),
    cli(f"{E} --rerun existing.rrd", "error: --rerun existing.rrd already exists; pass --force to overwrite it"),
    cli(f"{E} --rerun ro/e.rrd", "error: --rerun ro/e.rrd: cannot create it, folder ro is not writable"),
    cli(f"{E} --rerun out.txt", "error: --rerun takes a path ending in .rrd or 'spawn', got 'out.txt'"),
    # ---- offroad_sim.view
    cli(f"{V} --rerun existing.rrd", "error: --rerun existing.rrd already exists; pass --force to overwrite it"),
    cli(f"{V} --episodes inf", "error: argument --episodes: expected a positive integer, got 'inf'"),
    cli(f"{V} --mesh-cell 0", "error: argument --mesh-cell: expected a finite number > 0, got '0'"),
    cli(f"{V} --rerun notes.txt/v.rrd", "error: --rerun notes.txt/v.rrd: notes.txt is a file, not a folder"),
    cli(f"{V} --video existing.mp4", "error: --video existing.mp4 already exists; pass --force to overwrite it"),
    cli(f"{V} --video notes.txt/v.mp4", "error: --video notes.txt/v.mp4: notes.txt is a file, not a folder"),
    cli(f"{V} --video ro/v.mp4", "error: --video ro/v.mp4: cannot create it, folder ro is not writable"),
    cli(f"{V} --frame v.jpg", "error: --frame v.jpg: expected a file name ending in .png"),
    cli(f"{V} --width 0", "error: argument --width: expected a positive integer, got '0'"),
    # ---- offroad_sim.encoder (SWAE terrain encoder)
    cli(f"{ENC} train --epochs 0", "error: argument --epochs: expected a positive integer, got '0'"),
    cli(f"{ENC} train --lam nan", "error: argument --lam: expected a finite number >= 0, got 'nan'"),
    cli(f"{ENC} train --lr inf", "error: argument --lr: expected a finite number > 0, got 'inf'"),
    cli(f"{ENC} train --roughness-range 1 0", "error: --roughness-range 1 0: LOW must be below HIGH"),
    cli(f"{ENC} train --out notes.txt", "error: --out notes.txt: is a file, expected a folder"),
    cli(f"{ENC} train --out ro/swae", "error: --out ro/swae: cannot create it, folder ro is not writable"),
    cli(f"{ENC} evaluate --weights nowhere.npz", "error: --weights nowhere.npz: no such file"),
    cli(
        f"{ENC} evaluate --weights notes.txt",
        "error: cannot read SWAE weights file notes.txt: ValueError:",
        prefix=True,
    ),
    cli(f"{ENC} evaluate --png existing.png", "error: --png existing.png already exists; pass --force to overwrite it"),
    cli(f"{ENC} evaluate --data-cache notes.txt", "error: --data-cache notes.txt: is a file, expected a folder"),
    cli(f"{ENC} frobnicate", "error: argument command: invalid choice: 'frobnicate' (choose from 'train', 'evaluate')"),
    # ---- terrains.export
    cli(
        "python -m terrains.export --terrain lava x.glb",
        f"error: unknown terrain 'lava'; choose one of: {PRESET_NAMES}",
    ),
    cli(f"{X} --seed -1 x.glb", "error: argument --seed: expected a non-negative integer, got '-1'"),
    cli(f"{X} --stride 0 x.glb", "error: argument --stride: expected a positive integer, got '0'"),
    cli(f"{X} x.txt", "error: OUT x.txt: expected a file name ending in one of .glb, .obj, .ply"),
    cli(f"{X} existing.glb", "error: OUT existing.glb already exists; pass --force to overwrite it"),
    cli(f"{X} ro/x.glb", "error: OUT ro/x.glb: cannot create it, folder ro is not writable"),
    cli(f"{X} notes.txt/x.glb", "error: OUT notes.txt/x.glb: notes.txt is a file, not a folder"),
    # ---- experiments.lunarlander
    cli(f"{LL} weights --temperature inf", "error: argument --temperature: expected a finite number > 0, got 'inf'"),
    cli(f"{LL} compare --seeds x", "error: argument --seeds: expected a non-negative integer, got 'x'"),
    cli(
        f"{LL} weights --targets -13,4",
        "error: argument --targets: target '-13,4': gravity must lie in the open interval (-12.0, 0.0)",
    ),
    cli(
        f"{LL} compare --targets moon",
        "error: argument --targets: expected a target a..j or g,F_w (e.g. -7.5,4), got 'moon'",
    ),
    cli(
        f"{LL} weights --sources lander --json existing.json",
        "error: --json existing.json already exists; pass --force to overwrite it",
    ),
    cli(
        f"{LL} weights --sources lander",
        "error: lander/td3/T2/transition.pt: transition model takes obs dim 23, action dim 2; the env has obs 8, "
        "action 2",
    ),
    cli(f"{LL} all --out notes.txt", "error: --out notes.txt: is a file, expected a folder"),
    # ---- the env API (Python calls)
    py(f'{MAKE}, terrain="lava")', "ValueError", f"unknown terrain 'lava'; choose one of: {PRESET_NAMES}"),
    py(
        f'{MAKE}, terrain="grass", friction=float("nan"))',
        "TerrainSpecError",
        "friction must be a finite number, got nan",
    ),
    py(f'{MAKE}, terrain="grass", friction=-1)', "TerrainSpecError", "friction must lie in [0.05, 2], got -1.0"),
    py(
        f'{MAKE}, terrain="grass", frction=0.5)',
        "TypeError",
        "OffroadNavEnv.__init__() got an unexpected keyword argument 'frction'",
        prefix=True,
    ),
    py(
        'OffroadNavEnv(terrain=TerrainSpec(kind="rock", size_x=float("inf")))',
        "TerrainSpecError",
        "size_x must be a finite number, got inf",
    ),
    py(
        'TerrainSpec(kind="rock", cell_size=5)',
        "TerrainSpecError",
        "resolution too small: 5 x 5 cells (size 20.0 x 20.0 m at 5 m/cell); need at least 16 per side",
    ),
    py('TerrainSpec(kind="rock", seed=-1)', "TerrainSpecError", "seed must be a non-negative integer, got -1"),
    py("env.step(np.array([np.nan, 0.0]))", "ValueError", "action must be finite, got [nan, 0.0]"),
    py("env.step(np.zeros(3))", "ValueError", "action must have shape (2,), got (3,)"),
]

# ------------------------------------------------------------------------------------------ the sandbox
PREEXISTING = {
    "existing.rrd": b"a recording\n",
    "existing.json": b"{}\n",
    "existing.glb": b"a mesh\n",
    "existing.png": b"a figure\n",
    "existing.mp4": b"a video\n",
    "notes.txt": b"a file where a folder is expected\n",
    "full/keep.txt": b"precious\n",
    "ro/keep.txt": b"in a read-only folder\n",
}
"""Files every sandbox starts with (path -> bytes); `ro/` is made read-only."""

FIXTURES = {
    "grass": "a copy of policies/grass (model.zip, transition.pt, source.json, model_card.json)",
    "mixed": "policies/grass/model.zip with policies/lunarlander/td3/T1/transition.pt (8-d LunarLander)",
    "corrupt_zip": "policies/grass with model.zip cut to 40,000 bytes",
    "corrupt_pt": "policies/grass with transition.pt cut to 3,000 bytes",
    "lander": "copies of policies/lunarlander/td3/T1..T4 under lander/td3/, T2's transition.pt replaced by "
    "policies/grass/transition.pt (23-d off-road)",
    "trainrun": "a train run folder: config.json (grass, 2 envs) and a checkpoint zip without resume state",
    "adaptrun": "an adapt run folder: config.json recording --target rock",
    "adaptold": "an adapt run folder whose config.json records no command-line arguments (a run started from Python)",
}
"""Source folders built on demand: when a case's command names one."""


def _copy_source(src: Path, dst: Path) -> None:
    dst.mkdir(parents=True)
    for name in ("model.zip", "transition.pt", "source.json", "model_card.json"):
        if (src / name).is_file():
            shutil.copyfile(src / name, dst / name)


def _write_train_run(folder: Path) -> None:
    from offroad_sim.training.config import TrainConfig

    (folder / "checkpoints").mkdir(parents=True)
    config = {"config": TrainConfig(terrain="grass", n_envs=2).to_dict()}
    (folder / "config.json").write_text(json.dumps(config))
    with zipfile.ZipFile(folder / "checkpoints" / "latest.zip", "w") as archive:
        archive.writestr("data", "{}")


def _truncate(path: Path, size: int) -> None:
    path.write_bytes(path.read_bytes()[:size])


def build_sandbox(root: Path, case: Case) -> None:
    """Fill the empty folder `root` with PREEXISTING and the FIXTURES `case` names (the test then makes
    `ro/` read-only)."""
    for rel, data in PREEXISTING.items():
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / rel).write_bytes(data)
    words = set(case.command.replace("/", " ").split())
    if "grass" in words:
        _copy_source(SOURCE, root / "grass")
    if "mixed" in words:
        _copy_source(SOURCE, root / "mixed")
        shutil.copyfile(LANDER / "T1" / "transition.pt", root / "mixed" / "transition.pt")
    if "corrupt_zip" in words:
        _copy_source(SOURCE, root / "corrupt_zip")
        _truncate(root / "corrupt_zip" / "model.zip", 40_000)
    if "corrupt_pt" in words:
        _copy_source(SOURCE, root / "corrupt_pt")
        _truncate(root / "corrupt_pt" / "transition.pt", 3_000)
    if "trainrun" in words:
        _write_train_run(root / "trainrun")
    if "adaptrun" in words:
        (root / "adaptrun").mkdir()
        (root / "adaptrun" / "config.json").write_text(json.dumps({"args": {"target": "rock", "seeds": [0]}}))
    if "adaptold" in words:
        (root / "adaptold").mkdir()
        (root / "adaptold" / "config.json").write_text(json.dumps({"config": {"target": "rock"}}))
    if "lander" in words:
        for task in ("T1", "T2", "T3", "T4"):
            _copy_source(LANDER / task, root / "lander" / "td3" / task)
        shutil.copyfile(SOURCE / "transition.pt", root / "lander" / "td3" / "T2" / "transition.pt")


def snapshot(root: Path) -> dict[str, str]:
    """Relative path -> sha256 of every file (and 'dir' for every folder) under `root`."""
    return {
        str(p.relative_to(root)): "dir" if p.is_dir() else hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(root.rglob("*"))
    }


# ------------------------------------------------------------------------------------------ the table
def _cell(text: str) -> str:
    return "`" + text.replace("|", "\\|") + "`"


def render() -> str:
    """docs/reliability.md, generated from CASES."""
    n_cli = sum(not c.python for c in CASES)
    lines = [
        "# Reliability: bad input",
        "",
        "<!-- Generated by `python tests/reliability/make_table.py` from tests/reliability/reliability_cases.py;",
        "     tests/reliability/test_reliability.py runs every case and fails while this file differs. -->",
        "",
        f"Every case below is run by `tests/reliability/test_reliability.py` ({len(CASES)} cases: {n_cli} command "
        f"lines, {len(CASES) - n_cli} Python calls). One validation layer serves every command line: `runkit` "
        "(`runkit.cli.ArgumentParser` makes argparse's errors one line; its `type=` checks reject NaN, inf, negative "
        "and zero where meaningless at parse time; its path checks run before any work starts and create nothing); "
        "`carol.check_sources` checks a source's policy and transition model against the env's observation and "
        "action sizes.",
        "",
        "A command-line case runs as a process of its own whose working directory is a fresh sandbox (paths are "
        "relative "
        "to it) and passes when the command exits with code 2, prints exactly this one line on stderr (`...`: the "
        "line starts with it) and no traceback, and leaves the sandbox as it was: the sha256 of every pre-existing "
        "file is the same after the run and no file or folder was created (**unchanged**). `ro/` is made read-only "
        "with chmod 555 and, under root (which permission bits do not bind), `chattr +i`; where neither binds, "
        "the cases writing into it are skipped.",
        "",
        "The sandbox holds " + ", ".join(f"`{p}`" for p in PREEXISTING) + " (`ro/` is read-only), and the "
        "source folders a case names: " + "; ".join(f"`{k}/`: {v}" for k, v in FIXTURES.items()) + ".",
        "",
        "A Python case runs in-process with `gymnasium`, `np` (numpy), `OffroadNavEnv`, `TerrainSpec` and "
        '`env = gymnasium.make("offroad_sim/OffroadNav-v0", terrain="grass")` after `env.reset(seed=0)`; it '
        "passes when the call raises this exception with this message.",
        "",
        "| # | command or Python call | exit code / exception | message | unchanged |",
        "|---|---|---|---|---|",
    ]
    for i, case in enumerate(CASES, 1):
        outcome = case.exception if case.python else "2"
        message = case.message + (" ..." if case.prefix else "")
        lines.append(f"| {i} | {_cell(case.command)} | {outcome} | {_cell(message)} | yes |")
    return "\n".join(lines) + "\n"
