"""Load CARoL sources for OffroadNav: the artifact checks every command that takes --sources shares."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

from carol import Source, SourceLoadError, SpaceMismatchError, TransitionModelLoadError, check_sources, load_source
from offroad_sim.env import OffroadNavEnv
from runkit.errors import UsageError


class SourceError(UsageError, ValueError):
    """A source OffroadNav cannot use (unreadable, or not matching its spaces); names the file. A ValueError
    for Python callers, a UsageError (one line, exit code 2) for the command lines."""


class MissingSourceError(SourceError, FileNotFoundError):
    """A source's model or transition file does not exist; names the file."""


def load_sources(paths: Sequence[Path | tuple[Path, Path | None]]) -> list[Source]:
    """Load the sources (folders, or (model.zip, transition.pt or None) pairs: see carol.load_source) and check
    each policy and transition model against OffroadNav's observation and action spaces, and that the
    transition models predict the same dims; MissingSourceError or SourceError (naming the file and the
    mismatch) on any problem."""
    try:
        sources = [load_source(p) for p in paths]
        env = OffroadNavEnv(terrain="grass")
        check_sources(sources, env.observation_space, env.action_space)
    except FileNotFoundError as err:
        raise MissingSourceError(str(err)) from None
    except (SourceLoadError, SpaceMismatchError, TransitionModelLoadError) as err:
        raise SourceError(str(err)) from None
    dims = {tuple(s.transition_model.target_dims) for s in sources if s.transition_model is not None}
    if len(dims) > 1:
        raise SourceError(f"the sources' transition models predict different state dims: {sorted(dims)}")
    return sources


def source_friction(folder: Path) -> float | None:
    """The friction a source was trained at (its model_card.json's "friction"), or None without a card;
    SourceError when the card has no readable friction."""
    card = Path(folder) / "model_card.json"
    if not card.is_file():
        return None
    try:
        return float(json.loads(card.read_text())["friction"])
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise SourceError(f"{card}: no readable friction ({type(err).__name__}: {err})") from None
