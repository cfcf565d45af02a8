"""``render_mode="human"``: frames shown in a matplotlib window (where a display exists)."""

from __future__ import annotations

import numpy as np


class HumanWindow:
    """A window that shows RGB frames at up to ``fps`` frames per second."""

    def __init__(self, title: str, fps: int):
        try:
            import matplotlib.pyplot as plt
        except ImportError as e:  # pragma: no cover - depends on the install
            raise ImportError(
                "render_mode='human' draws with matplotlib: pip install 'ipgsim[human]'"
            ) from e
        self._plt = plt
        self._fps = fps
        plt.ion()
        self._fig, self._ax = plt.subplots(num=title)
        self._ax.set_axis_off()
        self._image = None

    def show(self, frame: np.ndarray) -> None:
        if self._image is None:
            self._image = self._ax.imshow(frame)
        else:
            self._image.set_data(frame)
        self._plt.pause(1.0 / self._fps)

    def close(self) -> None:
        self._plt.close(self._fig)
