"""TensorBoard logging: stable tags (train/, eval/, time/, pareto/), the config as text, HParams."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from torch.utils.tensorboard import SummaryWriter

from cskill.domain import Domain
from cskill.figure import subplots


def pareto_figure(domain: Domain, scores: np.ndarray, generation: int):
    """Scatter of the population's scores with the safe ones marked."""
    fig, ax = subplots(figsize=(4.5, 3.5), dpi=80)
    safe = domain.safe(scores)
    ax.scatter(scores[~safe, 0], scores[~safe, 1], s=12, c="tab:gray", label="population")
    ax.scatter(scores[safe, 0], scores[safe, 1], s=14, c="tab:green", label="meets safety rule")
    a, b = domain.objectives
    ax.set_xlabel(f"{a.name} ({a.sense.value})")
    ax.set_ylabel(f"{b.name} ({b.sense.value})")
    ax.set_title(f"{domain.name}: generation {generation}")
    ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


class Dashboard:
    """One run's TensorBoard writer; ``purge_step`` drops events past a resumed checkpoint."""

    def __init__(self, logdir: Path, purge_step: int | None = None):
        self.writer = SummaryWriter(str(logdir), purge_step=purge_step)

    def scalars(self, values: dict[str, float], step: int) -> None:
        for tag, v in values.items():
            self.writer.add_scalar(tag, v, step)

    def figure(self, tag: str, fig, step: int) -> None:
        self.writer.add_figure(tag, fig, step, close=True)

    def image(self, tag: str, img: np.ndarray, step: int) -> None:
        self.writer.add_image(tag, img, step, dataformats="HWC")

    def text(self, tag: str, text: str) -> None:
        self.writer.add_text(tag, text, 0)

    def hparams(self, hparams: dict, metrics: dict) -> None:
        self.writer.add_hparams(hparams, metrics, run_name=".")

    def close(self) -> None:
        self.writer.close()
