"""Whether a window can open here: decides `--rerun spawn`, the env's "human" render mode and the GL backend."""

from __future__ import annotations

import os
import sys


def has_display() -> bool:
    """True when a viewer window can open (an X11 or Wayland display, or macOS / Windows)."""
    return sys.platform in ("darwin", "win32") or bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
