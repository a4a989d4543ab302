"""The reward-curve figure both experiments draw: a grid of panels (one per target) of return against env steps,
one shared legend, saved as PNG."""

from __future__ import annotations

from pathlib import Path
from typing import Any


def panel_grid(panels: int, max_cols: int, size: tuple[float, float]) -> tuple[Any, Any]:
    """(figure, 2-D array of axes) for `panels` panels, at most `max_cols` per row, each `size` inches."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cols = min(max_cols, panels)
    rows = -(-panels // cols)
    return plt.subplots(rows, cols, figsize=(size[0] * cols, size[1] * rows), squeeze=False)


def label_panel(ax: Any, title: str) -> None:
    """A panel's title and its axes: env steps against return."""
    ax.set_title(title, fontsize=9)
    ax.set_xlabel("env steps", fontsize=8)
    ax.set_ylabel("return", fontsize=8)
    ax.tick_params(labelsize=7)


def save_grid(fig: Any, axes: Any, used: int, title: str, path: Path, legend_height: float) -> Path:
    """Hide the panels past the first `used`, add the first panel's legend in one row below (`legend_height`:
    the figure's bottom share kept for it) and `title` above, write `path` and close the figure."""
    import matplotlib.pyplot as plt

    for ax in list(axes.flat)[used:]:
        ax.axis("off")
    handles, labels = axes.flat[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=len(labels), fontsize=8, frameon=False)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0, legend_height, 1, 0.96))
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110, bbox_inches="tight")  # the one-row legend can be wider than the panels
    plt.close(fig)
    return path
