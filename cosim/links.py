"""Links: what happens to a signal between an output and an input.

A link carries a vector of scalars from one component to another, once per base
communication step. Each step the sender's current (published) value is pushed; the value
delivered to the receiver at step ``n`` is the newest sample that has arrived by then.

Impairments, in this order:

1. additive Gaussian noise (``noise_std``), drawn per sample and per scalar;
2. saturation to ``[min, max]``;
3. quantisation to multiples of ``quantization`` (round half to even);
4. delivery: a sample sent at step ``m`` arrives at ``m + d + j_m`` where ``d`` is the
   latency in steps and ``j_m`` is uniform in ``{0, ..., J}`` (jitter); it is lost with
   probability ``loss_probability``. The receiver holds the newest sample that has arrived
   (a late sample older than the one held is ignored). Before anything arrives it holds the
   sender's initial value.

Random draws come from the link's own generator (seeded from the scenario seed and the link
name) in a fixed order every step, so a run is reproducible whatever else changes.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

import numpy as np

from .timegrid import steps_of


@dataclass(frozen=True)
class LinkTiming:
    """A link's latency and jitter in base steps, and what the user asked for, in seconds."""

    delay_steps: int
    jitter_steps: int
    latency_s: float
    jitter_s: float

    @classmethod
    def from_seconds(cls, latency_s: float, jitter_s: float, step_s: float, name: str) -> LinkTiming:
        delay = steps_of(latency_s, step_s, f"links.{name}.latency_s")
        jitter = steps_of(jitter_s, step_s, f"links.{name}.jitter_s")
        return cls(delay, jitter, latency_s, jitter_s)


def link_seed(seed: int, name: str) -> np.random.SeedSequence:
    """An independent, stable random stream for the link called ``name``."""
    digest = hashlib.sha256(name.encode()).digest()
    return np.random.SeedSequence([seed, int.from_bytes(digest[:8], "little")])


class Link:
    """One link's buffer and impairments.

    Parameters
    ----------
    name : str
        The link's scenario name (also seeds its random stream).
    size : int
        Number of scalars carried.
    timing : LinkTiming
    noise_std, quantization : float
        In the signal's unit; 0 disables.
    saturation : (2,) float or None
    loss_probability : float
    seed : int
        The scenario seed.
    """

    def __init__(
        self,
        name: str,
        size: int,
        timing: LinkTiming,
        *,
        noise_std: float = 0.0,
        quantization: float = 0.0,
        saturation: tuple[float, float] | None = None,
        loss_probability: float = 0.0,
        seed: int = 0,
    ):
        self.name = name
        self.size = size
        self.timing = timing
        self.noise_std = noise_std
        self.quantization = quantization
        self.saturation = saturation
        self.loss_probability = loss_probability
        self._rng = np.random.default_rng(link_seed(seed, name))
        depth = timing.delay_steps + timing.jitter_steps + 1
        self._values = np.zeros((depth, size))
        self._arrival = np.zeros(depth, dtype=np.int64)
        self._sent = np.full(depth, -1, dtype=np.int64)
        self._held = np.zeros(size)
        self._held_sent = -1
        self._transparent = depth == 1 and loss_probability == 0.0

    @classmethod
    def from_plan(cls, link, seed: int) -> Link:
        """The manipulator of a row of the link table (:class:`cosim.plan.LinkPlan`)."""
        timing = LinkTiming(link.delay_steps, link.jitter_steps, link.latency_s, link.jitter_s)
        return cls(link.name, link.size, timing, noise_std=link.noise_std, quantization=link.quantization,
                   saturation=link.saturation, loss_probability=link.loss_probability, seed=seed)

    @property
    def is_ideal(self) -> bool:
        """True when the link delivers every value unchanged, without delay."""
        return self._transparent and self.noise_std == 0 and self.quantization == 0 and self.saturation is None

    def reset(self, initial: np.ndarray) -> None:
        """Start a run: the receiver holds ``initial`` (the sender's value at the start)."""
        self._values[:] = 0.0
        self._arrival[:] = 0
        self._sent[:] = -1
        self._held[:] = self._shape(np.asarray(initial, dtype=float).copy())
        self._held_sent = -1

    def _shape(self, value: np.ndarray) -> np.ndarray:
        """Saturation and quantisation, in place."""
        if self.saturation is not None:
            np.clip(value, self.saturation[0], self.saturation[1], out=value)
        if self.quantization > 0:
            np.round(value / self.quantization, out=value)
            value *= self.quantization
        return value

    def transfer(self, step: int, value: np.ndarray) -> np.ndarray:
        """Push the sender's ``value`` at base step ``step`` and return what arrives then.

        Must be called once per step with increasing ``step``. The returned array is owned
        by the link; copy it to keep it.
        """
        sample = value
        if self.noise_std > 0 or self.saturation is not None or self.quantization > 0:
            sample = value.copy()
            if self.noise_std > 0:
                sample += self._rng.normal(0.0, self.noise_std, self.size)
            self._shape(sample)
        jitter = int(self._rng.integers(0, self.timing.jitter_steps + 1)) if self.timing.jitter_steps else 0
        lost = bool(self._rng.random() < self.loss_probability) if self.loss_probability > 0 else False
        if self._transparent:
            if not lost:
                self._held[:] = sample
            return self._held
        slot = step % len(self._sent)
        self._values[slot] = sample
        self._arrival[slot] = step + self.timing.delay_steps + jitter
        self._sent[slot] = -2 if lost else step
        # newest sample that has arrived by now: arrived, not lost, newer than the one held
        ready = (self._sent > self._held_sent) & (self._arrival <= step)
        if ready.any():
            best = int(np.argmax(np.where(ready, self._sent, -3)))
            self._held[:] = self._values[best]
            self._held_sent = int(self._sent[best])
        return self._held
