"""The benchmarks' figures: matplotlib without a display, and one way to finish a plot."""

from __future__ import annotations


def pyplot():
    """matplotlib.pyplot on the Agg backend (no display needed)."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    return plt


def finish(fig, ax, path: str, legend: str = 'lower right') -> None:
    """Grid, legend, tight layout; written to `path` as a PNG, and said."""
    ax.grid(alpha=0.3)
    ax.legend(loc=legend)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    print(f'wrote {path}')
