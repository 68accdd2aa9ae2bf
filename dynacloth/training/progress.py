"""The training progress bar: it counts cycles (n_cycles per epoch), so it moves within an epoch."""

from __future__ import annotations

from typing import IO

from tqdm import tqdm

from dynacloth.agents.config import DDPGConfig


class TrainingProgress:
    """A tqdm bar over every cycle of the run (resumed-from epochs count as done), with a postfix of the
    epoch and cycle in progress, the episodes collected and gradient updates made so far, and the last
    and best test success. With enabled=False it writes nothing."""

    def __init__(
        self,
        config: DDPGConfig,
        start_epoch: int,
        best: float,
        enabled: bool = True,
        file: IO[str] | None = None,
        mininterval: float = 0.1,
    ) -> None:
        self._config = config
        self._epoch = start_epoch
        self._cycles_done = 0
        self._success: float | None = None
        self._best = best
        self.bar = tqdm(
            total=config.n_epochs * config.n_cycles,
            initial=start_epoch * config.n_cycles,
            desc="training",
            unit="cycle",
            disable=not enabled,
            file=file,
            mininterval=mininterval,
        )
        self._show(refresh=True)

    def cycle_done(self, epoch: int, cycle: int) -> None:
        """Cycle `cycle` (0-based) of epoch `epoch` has collected its episodes and made its updates."""
        self._epoch, self._cycles_done = epoch, cycle + 1
        self._show(refresh=False)
        self.bar.update(1)  # redraws, at most every mininterval seconds

    def epoch_done(self, epoch: int, success: float, best: float) -> None:
        """Epoch `epoch` is tested: show its test success and the best so far. With overlap_test that
        happens while a later epoch trains, whose place the bar keeps."""
        self._success, self._best = success, best
        if epoch + 1 > self._epoch:
            self._epoch, self._cycles_done = epoch + 1, 0
        self._show(refresh=True)

    def close(self) -> None:
        self.bar.close()

    def _show(self, refresh: bool) -> None:
        c, cycles_done = self._config, self._cycles_done
        cycles = self._epoch * c.n_cycles + cycles_done
        postfix = {
            "epoch": f"{min(self._epoch + 1, c.n_epochs)}/{c.n_epochs}",
            "cycle": f"{cycles_done}/{c.n_cycles}",
            "episodes": cycles * c.n_rollout_envs,
            "updates": cycles * c.n_batches,
        }
        if cycles_done == c.n_cycles:
            postfix["cycle"] = "testing"
        elif self._epoch >= c.n_epochs:
            postfix["cycle"] = "done"
        if self._success is not None:
            postfix["test_success"] = f"{self._success:.2f}"
        if self._best > float("-inf"):
            postfix["best"] = f"{self._best:.2f}"
        self.bar.set_postfix(postfix, refresh=refresh)
