"""The controller protocol."""

from __future__ import annotations

from typing import Protocol


class Controller(Protocol):
    """A sampled controller: `step` is called once per sample with the inputs by name."""

    inputs: tuple[str, ...]
    outputs: tuple[str, ...]

    def reset(self) -> None:
        """Return to the initial state."""

    def step(self, t: float, values: dict[str, float]) -> dict[str, float]:
        """Outputs by name at time `t` (s) from the input values by name."""
