"""Figures: joint curves, Pareto fronts, hypervolume curves (matplotlib, Agg)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np


def _save(fig, path, dpi: int) -> None:
    """``fig`` to the PNG ``path``, its colours reduced to a palette of 128 (a plot has
    few: about a third of the bytes, no visible change)."""
    fig.savefig(path, dpi=dpi)
    try:
        from PIL import Image
        with Image.open(path) as im:
            small = im.convert("RGB").quantize(colors=128)
        small.save(path, optimize=True)
    except (ImportError, OSError):  # pragma: no cover - matplotlib's PNG stays
        pass


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def plot_joint_curves(path: str | os.PathLike, t_s: np.ndarray, joint_names, curves: dict,
                      title: str = "", max_seconds: float | None = 3.0) -> Path:
    """One panel per joint; ``curves`` maps a label to ``float[T, J]`` radians."""
    plt = _plt()
    n = len(joint_names)
    cols = 4
    rows = (n + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(4 * cols, 2.2 * rows), sharex=True,
                             squeeze=False)
    sel = slice(None) if max_seconds is None else t_s <= max_seconds
    for j, name in enumerate(joint_names):
        ax = axes[j // cols][j % cols]
        for label, q in curves.items():
            ax.plot(t_s[sel], np.degrees(np.asarray(q)[sel, j]), label=label, lw=1.2)
        ax.set_title(name, fontsize=9)
        ax.tick_params(labelsize=7)
        ax.locator_params(nbins=4)  # few ticks: each costs the drawing a line and a label
        ax.grid(alpha=0.3)
    for k in range(n, rows * cols):
        axes[k // cols][k % cols].axis("off")
    axes[0][0].legend(fontsize=7)
    fig.supxlabel("time (s)")
    fig.supylabel("angle (deg)")
    if title:
        fig.suptitle(title)
    # Fixed margins: tight_layout measures every tick label of the grid (4.7 s of
    # the plot's 12.5 s under a profiler on 2 cores).
    fig.subplots_adjust(left=0.06, right=0.99, bottom=0.5 / fig.get_figheight(),
                        top=1 - 0.8 / fig.get_figheight(), wspace=0.22, hspace=0.45)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    _save(fig, path, 90)
    plt.close(fig)
    return path


def _finish(plt, fig, ax, path, title):
    if title:
        ax.set_title(title)
    fig.tight_layout()
    _save(fig, path, 100)
    plt.close(fig)
    return Path(path)


def plot_front(path, F: np.ndarray, labels=("duration", "modification"), all_points=None,
               title: str = "", others: dict | None = None,
               front_label: str = "Pareto front") -> Path:
    """Scatter of a two-objective front (first two columns), optionally over all
    points, and ``others`` (label -> points[n, 2]), e.g. the same front
    re-simulated elsewhere, each point joined to its front point."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(5, 4))
    if all_points is not None and len(all_points):
        ax.scatter(all_points[:, 0], all_points[:, 1], s=6, c="0.75", label="population")
    order = np.argsort(F[:, 0])
    ax.plot(F[order, 0], F[order, 1], "o-", ms=4, c="C3", label=front_label)
    for i, (label, P) in enumerate((others or {}).items()):
        ax.plot(np.stack([F[:, 0], P[:, 0]]), np.stack([F[:, 1], P[:, 1]]), c="0.6", lw=0.6)
        ax.scatter(P[:, 0], P[:, 1], s=14, marker="x", c=f"C{i}", label=label, zorder=3)
    ax.set_xlabel(labels[0])
    ax.set_ylabel(labels[1])
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _finish(plt, fig, ax, path, title)


def plot_curve(path, x, ys: dict, xlabel: str, ylabel: str, title: str = "") -> Path:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(5, 3.5))
    for label, y in ys.items():
        ax.plot(x, y, label=label)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    if len(ys) > 1:
        ax.legend(fontsize=8)
    return _finish(plt, fig, ax, path, title)


def plot_robustness(path: str | os.PathLike, rob: dict) -> Path:
    """Share of worlds walked per kind (bars), and where the falls happened: the
    direction of the last push before each fall (polar histogram, 0 deg =
    forward, 90 deg = left) and the gait phase at each fall."""
    plt = _plt()
    kinds = rob["kinds"]
    fig = plt.figure(figsize=(13, 4))
    ax = fig.add_subplot(1, 3, 1)
    names = list(kinds)
    share = [100 * kinds[k]["walk_share"] for k in names]
    ax.barh(names[::-1], share[::-1], color="#4a7ab0")
    for i, v in enumerate(share[::-1]):
        ax.text(min(v + 1, 88), i, f"{v:.0f}%", va="center", fontsize=8)
    ax.set_xlim(0, 100)
    ax.axvline(90, color="k", lw=0.8, ls="--")
    ax.set_xlabel(f"worlds walked for {rob['episode_s']:g} s (%, of {rob['trials']})")
    ax.tick_params(labelsize=8)
    falls = [f for k in names for f in kinds[k]["falls"]]
    pushed = [f["push_deg"] for f in falls if "push_deg" in f]
    pax = fig.add_subplot(1, 3, 2, projection="polar")
    if pushed:
        bins = np.linspace(-np.pi, np.pi, 17)
        h, _ = np.histogram(np.radians(pushed), bins)
        pax.bar(bins[:-1], h, width=np.diff(bins), align="edge", color="#c0504d", alpha=0.8)
    pax.set_title("last push before a fall (0 = forward, 90 = left)", fontsize=9)
    pax.tick_params(labelsize=7)
    hax = fig.add_subplot(1, 3, 3)
    if falls:
        hax.hist([f["phase"] for f in falls], bins=10, range=(0, 1), color="#9bbb59")
    hax.set_xlabel("gait phase at the fall (0 = left heel strike)")
    hax.set_ylabel("falls")
    fig.suptitle(f"solution {rob['solution']}: robustness", fontsize=10)
    fig.tight_layout()
    path = Path(path)
    _save(fig, path, 90)
    plt.close(fig)
    return path


def plot_gait_cycle(path, curves: dict, title: str = "") -> Path:
    """Each joint over a normalised gait cycle (0-100 %, from a left heel strike):
    the human's mean stride and its between-stride band (one standard
    deviation), the reference the robot followed and the robot's mean stride.
    ``curves``: joint -> {``robot``, ``human_mean``, ``human_std``, ``reference``}
    (degrees, equally many samples)."""
    plt = _plt()
    names = list(curves)
    cols = min(4, max(1, len(names)))
    rows = max(1, (len(names) + cols - 1) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.6 * cols, 2.5 * rows), squeeze=False,
                             sharex=True)
    for i, name in enumerate(names):
        ax, c = axes[i // cols][i % cols], curves[name]
        x = np.linspace(0, 100, len(c["robot"]))
        m, s = np.asarray(c["human_mean"]), np.asarray(c["human_std"])
        ax.fill_between(x, m - s, m + s, color="0.8", label="human ±1 sd")
        ax.plot(x, m, color="0.35", lw=1.4, label="human mean")
        if c.get("reference") is not None:
            ax.plot(x, c["reference"], "--", color="tab:orange", lw=1.1, label="reference")
        ax.plot(x, c["robot"], color="tab:blue", lw=1.6, label="robot")
        ax.set_title(name, fontsize=9)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    for k in range(len(names), rows * cols):
        axes[k // cols][k % cols].axis("off")
    if names:
        axes[0][0].legend(fontsize=6)
    else:
        axes[0][0].text(0.5, 0.5, "no whole stride to compare", ha="center", va="center")
    fig.supxlabel("gait cycle (%), from a left heel strike")
    fig.supylabel("angle (deg)")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    _save(fig, path, 90)
    plt.close(fig)
    return Path(path)
