"""Episode-major replay buffer: fixed-horizon episodes in preallocated arrays, oldest overwritten first."""

from __future__ import annotations

import numpy as np

from dynacloth.replay.episode import EPISODE_KEYS, EpisodeBatch
from dynacloth.replay.her import RewardFn, TransitionBatch, sample_her_transitions


class EpisodeReplayBuffer:
    """Holds up to capacity // horizon whole episodes as {key: (episodes, T(+1), dim)} arrays."""

    def __init__(self, capacity_transitions: int, horizon: int) -> None:
        if horizon < 1:
            raise ValueError(f"horizon must be at least 1, got {horizon}")
        if capacity_transitions < horizon:
            raise ValueError(
                f"capacity of {capacity_transitions} transitions holds no episode of {horizon} steps"
            )
        self.horizon = horizon
        self.max_episodes = capacity_transitions // horizon
        self._storage: EpisodeBatch | None = None
        self._size = 0
        self._next = 0
        """Slot the next episode goes to; slots [0, size) are filled."""

    @classmethod
    def from_episodes(cls, episodes: EpisodeBatch) -> EpisodeReplayBuffer:
        """A buffer sized to hold exactly these episodes (the demonstration buffer)."""
        buffer = cls(episodes.n_episodes * episodes.horizon, episodes.horizon)
        buffer.store(episodes)
        return buffer

    @property
    def n_episodes(self) -> int:
        return self._size

    @property
    def n_transitions(self) -> int:
        return self._size * self.horizon

    def store(self, episodes: EpisodeBatch) -> None:
        """Append episodes; when full, the oldest episodes are overwritten (FIFO)."""
        if episodes.horizon != self.horizon:
            raise ValueError(f"episodes have horizon {episodes.horizon}, buffer expects {self.horizon}")
        if self._storage is None:
            # np.zeros maps untouched pages lazily, so a 1e6-transition buffer costs memory only as it fills.
            self._storage = EpisodeBatch(
                *(np.zeros((self.max_episodes, *np.shape(a)[1:]), dtype=np.float32) for a in episodes)
            )
        for key, target, source in zip(EPISODE_KEYS, self._storage, episodes, strict=True):
            if target.shape[1:] != np.shape(source)[1:]:
                raise ValueError(
                    f"'{key}' has shape {np.shape(source)[1:]} per episode, buffer holds {target.shape[1:]}"
                )
        slots = (self._next + np.arange(episodes.n_episodes)) % self.max_episodes
        for target, source in zip(self._storage, episodes, strict=True):
            target[slots] = source
        self._next = int((self._next + episodes.n_episodes) % self.max_episodes)
        self._size = min(self._size + episodes.n_episodes, self.max_episodes)

    def episodes(self) -> EpisodeBatch:
        """Views of the filled slots (in slot order, not insertion order)."""
        if self._storage is None:
            raise ValueError("the replay buffer is empty")
        return EpisodeBatch(*(array[: self._size] for array in self._storage))

    def sample(
        self,
        batch_size: int,
        future_p: float,
        reward_fn: RewardFn,
        rng: np.random.Generator,
        n_step: int = 1,
        gamma: float = 1.0,
    ) -> TransitionBatch:
        """HER-sample batch_size transitions from the stored episodes (n_step > 1: n-step returns)."""
        return sample_her_transitions(self.episodes(), batch_size, future_p, reward_fn, rng, n_step, gamma)

    def state_dict(self) -> dict[str, object]:
        """Filled contents and write position, as plain arrays and ints."""
        arrays = {} if self._storage is None else dict(zip(EPISODE_KEYS, self.episodes(), strict=True))
        return {
            "horizon": self.horizon,
            "max_episodes": self.max_episodes,
            "size": self._size,
            "next": self._next,
            "arrays": arrays,
        }

    def load_state_dict(self, state: dict[str, object]) -> None:
        if state["horizon"] != self.horizon or state["max_episodes"] != self.max_episodes:
            raise ValueError(
                f"checkpointed buffer holds {state['max_episodes']} episodes of {state['horizon']} steps, "
                f"this one {self.max_episodes} of {self.horizon}"
            )
        self._storage, self._size, self._next = None, 0, 0
        arrays = state["arrays"]
        assert isinstance(arrays, dict)
        if arrays:
            self.store(EpisodeBatch(**{key: np.asarray(arrays[key]) for key in EPISODE_KEYS}))
        self._size, self._next = int(state["size"]), int(state["next"])  # type: ignore[arg-type]
