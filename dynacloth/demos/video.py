"""Writing rendered frames: an mp4 streamed frame by frame, and a strip of evenly spaced frames as one PNG."""

from __future__ import annotations

import os
from pathlib import Path
from types import TracebackType

import numpy as np

STRIP_GAP = 4
"""White pixels between neighbouring frames of a strip."""


class Mp4Writer:
    """Streams frames into an .mp4 without keeping them; the file appears under its name only when closed.

    Frames go to a temporary file beside ``path`` (same suffix, so ffmpeg picks the same container),
    which replaces ``path`` on a clean exit and is deleted if the ``with`` block raises.
    """

    def __init__(self, path: str | os.PathLike[str], fps: float) -> None:
        if not fps > 0:
            raise ValueError(f"fps: must be > 0, got {fps}")
        self.path = Path(path)
        self.fps = fps
        self.frames = 0
        self._temporary = self.path.with_name(f".{self.path.stem}.partial{self.path.suffix}")
        self._writer = None

    def __enter__(self) -> Mp4Writer:
        import imageio.v2 as imageio

        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._writer = imageio.get_writer(self._temporary, fps=self.fps, format="FFMPEG")
        return self

    def __call__(self, frame: np.ndarray) -> None:
        assert self._writer is not None, "Mp4Writer is used inside a with block"
        self._writer.append_data(frame)
        self.frames += 1

    def __exit__(
        self, kind: type[BaseException] | None, error: BaseException | None, trace: TracebackType | None
    ) -> None:
        assert self._writer is not None
        self._writer.close()
        if kind is None:
            os.replace(self._temporary, self.path)
        else:
            self._temporary.unlink(missing_ok=True)


class StripFrames:
    """Keeps ``count`` evenly spaced frames (the first and the last included) of a stream of ``expected``.

    Only the chosen frames are kept, so memory stays at ``count`` frames however long the stream. If the
    stream ends early (an episode truncated by a diverging simulation), the frames it never reached are
    replaced by its last frame, so a strip always has ``count`` frames.
    """

    def __init__(self, count: int, expected: int) -> None:
        if count < 1:
            raise ValueError(f"count: must be >= 1 frame, got {count}")
        if expected < 1:
            raise ValueError(f"expected: must be >= 1 frame, got {expected}")
        self.count = count
        self._picks = np.linspace(0, expected - 1, count).round().astype(int)
        self._kept: list[np.ndarray] = []
        self._last: np.ndarray | None = None
        self._seen = 0

    def __call__(self, frame: np.ndarray) -> None:
        # A pick index can repeat when count > expected; keep the frame once per pick.
        for _ in range(int(np.sum(self._picks == self._seen))):
            self._kept.append(frame)
        self._last = frame
        self._seen += 1

    def frames(self) -> list[np.ndarray]:
        if self._last is None:
            raise ValueError("no frame was rendered, so there is no strip to make")
        return self._kept + [self._last] * (self.count - len(self._kept))


def strip_image(frames: list[np.ndarray], gap: int = STRIP_GAP) -> np.ndarray:
    """The frames side by side, left to right, separated by ``gap`` white columns: (H, n W + (n-1) gap, 3)."""
    if not frames:
        raise ValueError("frames: need at least one frame")
    shapes = {frame.shape for frame in frames}
    if len(shapes) != 1:
        raise ValueError(f"frames: all must have the same shape, got {sorted(shapes)}")
    height = frames[0].shape[0]
    spacer = np.full((height, gap, *frames[0].shape[2:]), 255, dtype=frames[0].dtype)
    pieces: list[np.ndarray] = []
    for index, frame in enumerate(frames):
        if index:
            pieces.append(spacer)
        pieces.append(frame)
    return np.concatenate(pieces, axis=1)


def write_png(path: str | os.PathLike[str], image: np.ndarray) -> Path:
    import imageio.v2 as imageio

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    imageio.imwrite(path, image)
    return path
