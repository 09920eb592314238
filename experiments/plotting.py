"""Matplotlib helpers shared by every figure: headless backend, the sheet outline, saving."""

from __future__ import annotations

from pathlib import Path


def pyplot():
    """``matplotlib.pyplot`` on the headless Agg backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def draw_sheet(ax, label: str | None = None, lw: float = 0.8) -> None:
    """The 1200 x 600 mm Styrofoam sheet's outline, in floor coordinates."""
    from beetle_sim.body import Arena

    arena = Arena()
    ax.add_patch(
        pyplot().Rectangle(
            (-arena.length_mm / 2, -arena.width_mm / 2),
            arena.length_mm,
            arena.width_mm,
            fill=False,
            ec="0.6",
            lw=lw,
            label=label,
        )
    )


def save(fig, path: Path, dpi: int = 110, rect=None, layout: bool = True) -> Path:
    """Lay out (within ``rect`` if given; ``layout=False`` for a figure whose margins are set
    already), write and close a figure; return its path."""
    if layout:
        fig.tight_layout(rect=rect)
        # tight_layout leaves a placeholder layout engine, for which savefig draws the whole
        # figure once more before drawing it into the file; the layout is done, so drop it.
        fig.set_layout_engine(None)
    fig.savefig(path, dpi=dpi)
    pyplot().close(fig)
    return path
