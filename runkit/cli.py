"""Command-line validation shared by every CLI of the project: one-line errors, numbers, paths.

    from runkit.cli import ArgumentParser, positive_int, float_range, check_output_file

    parser = ArgumentParser(prog="python -m pkg.tool", description=__doc__)
    parser.add_argument("--episodes", type=positive_int, default=20, help="episodes to run")
    parser.add_argument("--friction", type=float_range(0, 2, include_low=False), help="override the friction")
    args = parser.parse_args()
    try:
        check_output_file(args.json, "--json", args.force, suffixes=(".json",))   # before any work starts
    except UsageError as err:
        fail(str(err))

- `ArgumentParser`: argparse's own errors are ONE line, `error: argument --x: ...`, on stderr, exit code 2
  (no usage block); abbreviated flags are refused; `--help` shows each option's default as a user types it
  (paths relative to the working folder, lists space-separated) and ends with INPUT_ERRORS, the promise every
  command keeps about bad input. Subparsers are of the same class.
  `parser.add_check(check)`: a check of several arguments together, run after parsing (its UsageError is a
  parse error).
- Number types (argparse `type=`): they reject with `argparse.ArgumentTypeError`, so the message is one
  line naming the flag: `positive_int`, `nonnegative_int`, `positive_float`, `nonnegative_float`,
  `finite_float`, `float_range(low, high)`. Every float type rejects NaN and +-inf.
- Path checks (raise `UsageError` with a one-line message naming the flag; they leave NOTHING
  behind, so they can run before any work starts): `check_input_file`, `check_input_dir`,
  `check_output_file`, `check_output_dir` (a writable folder is probed with a file made and removed at once).

Stdlib only: runkit is the bottom layer and imports nothing of the project.
"""

from __future__ import annotations

import argparse
import math
import os
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, NoReturn

from runkit.errors import UsageError, fail

__all__ = [
    "INPUT_ERRORS",
    "ArgumentParser",
    "FloatRange",
    "add_field_flags",
    "field_flag_values",
    "HelpFormatter",
    "check_input_dir",
    "check_input_file",
    "check_output_dir",
    "check_output_file",
    "finite_float",
    "float_range",
    "nonnegative_float",
    "nonnegative_int",
    "positive_float",
    "positive_int",
]


# ------------------------------------------------------------------------------------------ the parser
INPUT_ERRORS = (
    "Every argument is checked before any work starts: bad input prints one line `error: ...` on stderr\n"
    "and exits with code 2; existing outputs are kept unless --force."
)
"""The epilog of every ArgumentParser's --help (printed as written: the description's formatter keeps its
line break)."""


def shown_default(value: Any) -> str:
    """`value` as a user types it on the command line: a path relative to the working folder when it lies
    inside it, a list or tuple space-separated."""
    if isinstance(value, (list, tuple)):
        return " ".join(shown_default(v) for v in value)
    if isinstance(value, Path):
        try:
            return str(value.resolve().relative_to(Path.cwd().resolve())) if value.is_absolute() else str(value)
        except ValueError:
            return str(value)
    return str(value)


class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Keeps the description's line breaks and appends `(default: X)` to an option's help, X as a user types
    it (`shown_default`).

    Nothing is appended when the help already says `(default...` itself, or when the default carries no
    information (None, a flag's False/True, a required option).
    """

    def _expand_help(self, action: argparse.Action) -> str:  # argparse's, with the default as shown_default
        params = {k: v for k, v in dict(vars(action), prog=self._prog).items() if v is not argparse.SUPPRESS}
        params = {k: getattr(v, "__name__", v) for k, v in params.items()}
        if params.get("choices") is not None:
            params["choices"] = ", ".join(str(c) for c in params["choices"])
        if "default" in params:
            params["default"] = shown_default(action.default)
        return self._get_help_string(action) % params

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        default = action.default
        if (
            "%(default)" in text
            or "(default" in text
            or default is None
            or default is argparse.SUPPRESS
            or isinstance(default, bool)
            or action.required
            or not (action.option_strings or action.nargs in (argparse.OPTIONAL, argparse.ZERO_OR_MORE))
        ):
            return text
        return f"{text} (default: %(default)s)" if text else "(default: %(default)s)"


class ArgumentParser(argparse.ArgumentParser):
    """argparse.ArgumentParser whose errors are one line `error: ...` on stderr with exit code 2.

    The default formatter is `HelpFormatter` (raw description, defaults shown) and the default epilog
    INPUT_ERRORS; abbreviated flags (`--episode` for `--episodes`) are refused; `add_subparsers` makes
    subparsers of this class, so they behave the same. `add_check` adds a check of several arguments together.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", HelpFormatter)
        kwargs.setdefault("epilog", INPUT_ERRORS)
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)
        self._checks: list[Callable[[argparse.Namespace], None]] = []

    def add_check(self, check: Callable[[argparse.Namespace], None]) -> None:
        """Run `check(namespace)` after this parser (or subparser) has parsed its arguments; a UsageError it
        raises is a parse error (one line, exit code 2, before any work)."""
        self._checks.append(check)

    def parse_known_args(  # type: ignore[override]
        self, args: Sequence[str] | None = None, namespace: argparse.Namespace | None = None
    ) -> tuple[argparse.Namespace, list[str]]:
        namespace, extras = super().parse_known_args(args, namespace)
        for check in self._checks:
            try:
                check(namespace)
            except UsageError as err:
                self.error(str(err))
        return namespace, extras

    def given_dests(self, argv: Sequence[str] | None) -> set[str]:
        """The dests of the options `argv` sets explicitly (defaults excluded); the checks are not run again."""
        defaults = {action: action.default for action in self._actions}
        checks, self._checks = self._checks, []
        try:
            for action in defaults:
                action.default = argparse.SUPPRESS
            return set(vars(self.parse_args(argv)))
        finally:
            for action, default in defaults.items():
                action.default = default
            self._checks = checks

    def error(self, message: str) -> NoReturn:
        fail(message)


# ------------------------------------------------------------------------------------------ numbers
def _parse(text: str, parse: Callable[[str], Any], expected: str) -> Any:
    try:
        return parse(text.strip())
    except (ValueError, OverflowError):
        raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}") from None


def _integer(text: str, low: int, expected: str) -> int:
    value = _parse(text, int, expected)
    if value < low:
        raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}")
    return value


def _finite(text: str, expected: str) -> float:
    value = _parse(text, float, expected)
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}")
    return value


def positive_int(text: str) -> int:
    """An integer >= 1."""
    return _integer(text, 1, "a positive integer")


def nonnegative_int(text: str) -> int:
    """An integer >= 0."""
    return _integer(text, 0, "a non-negative integer")


def finite_float(text: str) -> float:
    """Any finite number (NaN and +-inf rejected)."""
    return _finite(text, "a finite number")


def positive_float(text: str) -> float:
    """A finite number > 0."""
    value = _finite(text, "a finite number > 0")
    if not value > 0:
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, got {text!r}")
    return value


def nonnegative_float(text: str) -> float:
    """A finite number >= 0."""
    value = _finite(text, "a finite number >= 0")
    if not value >= 0:
        raise argparse.ArgumentTypeError(f"expected a finite number >= 0, got {text!r}")
    return value


class FloatRange:
    """An argparse `type=` accepting finite numbers in the range from `low` to `high` (the bounds included or not).

    The rejection message states the range in interval notation, e.g. `expected a number in (0, 2], got 'nan'`;
    `interval` holds that notation (for help texts).
    """

    def __init__(self, low: float, high: float, include_low: bool, include_high: bool) -> None:
        if not (math.isfinite(low) and math.isfinite(high) and low <= high):
            raise ValueError(f"float_range needs finite low <= high, got {low}, {high}")
        self.low, self.high, self.include_low, self.include_high = low, high, include_low, include_high
        self.interval = f"{'[' if include_low else '('}{low:g}, {high:g}{']' if include_high else ')'}"
        self.__name__ = f"float_range{self.interval}"

    def __call__(self, text: str) -> float:
        value = _finite(text, f"a number in {self.interval}")
        above = value >= self.low if self.include_low else value > self.low
        below = value <= self.high if self.include_high else value < self.high
        if not (above and below):
            raise argparse.ArgumentTypeError(f"expected a number in {self.interval}, got {text!r}")
        return value


def float_range(low: float, high: float, *, include_low: bool = True, include_high: bool = True) -> FloatRange:
    """A `FloatRange` type from `low` to `high`, both bounds included unless told otherwise."""
    return FloatRange(low, high, include_low, include_high)


def add_field_flags(parser: argparse.ArgumentParser, defaults: object, flags: Sequence[tuple[str, Any, str]]) -> None:
    """Add each (flag, type, help) of `flags` with the default of the field of `defaults` (a settings object) that
    the flag names: `--batch-size` takes defaults.batch_size."""
    for flag, kind, text in flags:
        parser.add_argument(flag, type=kind, default=getattr(defaults, flag[2:].replace("-", "_")), help=text)


def field_flag_values(args: argparse.Namespace, flags: Sequence[tuple[str, Any, str]]) -> dict[str, Any]:
    """What `args` holds for the (flag, type, help) `flags` that add_field_flags added, by field name
    (`--batch-size`: batch_size), to build the settings object back: `Settings(**field_flag_values(...))`."""
    names = [flag[2:].replace("-", "_") for flag, _, _ in flags]
    return {name: getattr(args, name) for name in names}


# ------------------------------------------------------------------------------------------ paths
def check_input_file(path: str | os.PathLike[str], flag: str) -> Path:
    """`path` as a Path if it is an existing, readable file; UsageError naming `flag` otherwise."""
    path = Path(path)
    if not path.exists():
        raise UsageError(f"{flag} {path}: no such file")
    if path.is_dir():
        raise UsageError(f"{flag} {path}: is a folder, expected a file")
    if not path.is_file():
        raise UsageError(f"{flag} {path}: not a regular file")
    if not os.access(path, os.R_OK):
        raise UsageError(f"{flag} {path}: not readable (permission denied)")
    return path


def check_input_dir(path: str | os.PathLike[str], flag: str) -> Path:
    """`path` as a Path if it is an existing folder that can be listed and read; UsageError otherwise."""
    path = Path(path)
    if not path.exists():
        raise UsageError(f"{flag} {path}: no such folder")
    if not path.is_dir():
        raise UsageError(f"{flag} {path}: is a file, expected a folder")
    if not os.access(path, os.R_OK | os.X_OK):
        raise UsageError(f"{flag} {path}: folder not readable (permission denied)")
    return path


def check_output_file(path: str | os.PathLike[str], flag: str, force: bool, suffixes: Sequence[str] = ()) -> Path:
    """`path` as a Path if a file can be written there; UsageError naming `flag` otherwise.

    Refused: an existing folder; a name not ending in one of `suffixes` (when given, case-insensitive); an
    existing file unless `force` (and then it must be writable); a path whose nearest existing ancestor is
    a file or a folder that is not writable. Leaves nothing behind.
    """
    path = Path(path)
    if path.is_dir():
        raise UsageError(f"{flag} {path}: is a folder, expected a file name")
    if suffixes and path.suffix.lower() not in {s.lower() for s in suffixes}:
        names = suffixes[0] if len(suffixes) == 1 else "one of " + ", ".join(suffixes)
        raise UsageError(f"{flag} {path}: expected a file name ending in {names}")
    if path.exists() or path.is_symlink():
        if not force:
            raise UsageError(f"{flag} {path} already exists; pass --force to overwrite it")
        if not os.access(path, os.W_OK):
            raise UsageError(f"{flag} {path}: not writable (permission denied)")
    _check_creatable(path, flag)
    return path


def check_output_dir(path: str | os.PathLike[str], flag: str, force: bool, hint: str = "") -> Path:
    """`path` as a Path if an output folder can be made there; UsageError naming `flag` otherwise.

    Refused: a file at `path`; an existing non-empty folder unless `force` (`hint`, e.g. "or --resume to
    continue it", is appended to that message); an existing folder that is not writable; a path whose
    nearest existing ancestor is a file or a folder that is not writable. Leaves nothing behind.
    """
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise UsageError(f"{flag} {path}: is a file, expected a folder")
    if path.is_dir():
        if not force and any(path.iterdir()):
            extra = f" {hint.strip()}" if hint.strip() else ""
            raise UsageError(f"{flag} {path} already exists and is not empty; pass --force to overwrite it{extra}")
        if not _writable_folder(path):
            raise UsageError(f"{flag} {path}: folder is not writable (permission denied)")
        return path
    _check_creatable(path, flag)
    return path


def _writable_folder(folder: Path) -> bool:
    """Whether a file can be made in `folder`: a probe file is made and removed at once (os.access alone
    says yes to root on /proc and /sys, where nothing can be created)."""
    if not os.access(folder, os.W_OK | os.X_OK):
        return False
    try:
        fd, probe = tempfile.mkstemp(prefix=".write-probe-", dir=folder)
    except OSError:
        return False
    os.close(fd)
    os.unlink(probe)
    return True


def _check_creatable(path: Path, flag: str) -> None:
    """UsageError unless the nearest existing ancestor of `path` is a writable folder."""
    ancestor = path.parent
    while not (ancestor.exists() or ancestor.is_symlink()) and ancestor != ancestor.parent:
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise UsageError(f"{flag} {path}: {ancestor} is a file, not a folder")
    if not _writable_folder(ancestor):
        raise UsageError(f"{flag} {path}: cannot create it, folder {ancestor} is not writable")
