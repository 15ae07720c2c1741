"""A tqdm progress bar for stable-baselines3's ``learn`` (SB3's own needs ``rich``)."""

from __future__ import annotations

from stable_baselines3.common.callbacks import BaseCallback
from tqdm.auto import tqdm

__all__ = ["TqdmCallback"]


class TqdmCallback(BaseCallback):
    """Advance a bar by the env steps of every vectorised step; shows the mean episode return."""

    def __init__(self, total: int, initial: int = 0):
        super().__init__()
        self._total, self._initial = total, initial
        self._bar: tqdm | None = None

    def _on_training_start(self) -> None:
        self._bar = tqdm(total=self._total, initial=self._initial, unit="step",
                         dynamic_ncols=True)

    def _on_step(self) -> bool:
        self._bar.update(self.training_env.num_envs)
        buffer = self.model.ep_info_buffer
        if buffer:
            self._bar.set_postfix(ret=f"{sum(e['r'] for e in buffer) / len(buffer):.2f}",
                                  refresh=False)
        return True

    def _on_training_end(self) -> None:
        self._bar.close()
