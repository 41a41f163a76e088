"""Figures of a run: the paper's Fig. 3 (position errors) and Fig. 4 (joint velocities)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .simulate import Run

__all__ = ["plot_position_error", "plot_joint_velocities", "write_plots"]


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_position_error(run: Run, path: str | Path) -> Path:
    """Each control point's |r_i - P_i| against time (Fig. 3), log scale."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 4), dpi=120)
    for i in range(run.errors.shape[1]):
        ax.semilogy(run.sample_times, np.maximum(run.errors[:, i], 1e-16), label=f"point {i + 1}")
    ax.set(
        xlabel="time [s]",
        ylabel="position error [m]",
        title=f"Position error (max {run.max_position_error:.2g})",
    )
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return Path(path)


def plot_joint_velocities(run: Run, path: str | Path) -> Path:
    """Joint velocities against time (Fig. 4)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 4), dpi=120)
    for j, name in enumerate(run.joint_names):
        ax.plot(run.sample_times, run.sample_dq[:, j], label=name)
    ax.set(xlabel="time [s]", ylabel="joint velocity [rad/s]", title="Joint velocities")
    ax.grid(True, alpha=0.3)
    ax.legend(ncol=3, fontsize="small")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return Path(path)


def write_plots(run: Run, directory: str | Path) -> list[Path]:
    """Write ``position_error.png`` and ``joint_velocities.png`` into ``directory``."""
    directory = Path(directory)
    return [
        plot_position_error(run, directory / "position_error.png"),
        plot_joint_velocities(run, directory / "joint_velocities.png"),
    ]
