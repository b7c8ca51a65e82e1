"""Result object of a time-domain simulation: data plus orbit/spectrum helpers."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from rotor_twin.signals.spectrum import Spectrum, amplitude_spectrum, leading_lines


@dataclass
class TimeResponse:
    """Recorded time response.

    ``outputs[:, i]`` is channel ``output_names[i]``: ``"<node>:x"`` and
    ``"<node>:y"`` displacements (m) of the requested nodes, then the probes
    by name. ``theta[:, j]`` is rotor j's shaft angle, ``speed`` the
    reference speed (rad/s), ``contact[:, k]`` whether fault k's force is
    non-zero.
    """

    t: np.ndarray
    speed: np.ndarray
    theta: np.ndarray
    outputs: np.ndarray
    output_names: list[str]
    contact: np.ndarray
    fault_names: list[str]
    nodes: list[str]
    speed_ratios: np.ndarray
    model_name: str = ""
    method: str = ""
    n_modes: int | None = None
    dt: float = 0.0
    steps_per_rev: float = 0.0
    n_steps: int = 0
    wall_time_s: float = 0.0  # whole call (reduction, setup, stepping)
    stepping_time_s: float = 0.0  # the time-stepping loop only
    info: dict = field(default_factory=dict)

    # ------------------------------------------------------------- access
    @property
    def duration_s(self) -> float:
        return self.n_steps * self.dt

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second of stepping."""
        w = self.stepping_time_s or self.wall_time_s
        return self.duration_s / w if w > 0 else float("inf")

    @property
    def us_per_step(self) -> float:
        """Wall time per step of the stepping loop (µs)."""
        return 1e6 * (self.stepping_time_s or self.wall_time_s) / max(self.n_steps, 1)

    @property
    def fs(self) -> float:
        """Sampling rate of the recorded samples (Hz)."""
        return 1.0 / (self.t[1] - self.t[0]) if self.t.size > 1 else 0.0

    def channel(self, name: str) -> np.ndarray:
        try:
            return self.outputs[:, self.output_names.index(name)]
        except ValueError:
            raise KeyError(f"no channel {name!r} (channels: {', '.join(self.output_names)})") \
                from None

    def orbit(self, node: str | int) -> tuple[np.ndarray, np.ndarray]:
        """(x, y) displacement of a recorded node (m)."""
        return self.channel(f"{node}:x"), self.channel(f"{node}:y")

    def radius(self, node: str | int) -> np.ndarray:
        x, y = self.orbit(node)
        return np.hypot(x, y)

    def max_radius(self, node: str | int) -> float:
        return float(self.radius(node).max())

    # -------------------------------------------------------- steady state
    def last_revolutions(self, n_revs: float, rotor: int = 0) -> TimeResponse:
        """The part of the record covering the last ``n_revs`` revolutions of a
        rotor (by its shaft angle)."""
        th = self.theta[:, rotor]
        keep = th > th[-1] - 2 * np.pi * n_revs + 1e-9 * max(abs(th[-1]), 1.0)
        return self._slice(keep)

    def steady_state(self, n_revs: float | None = None) -> TimeResponse:
        """Last ``n_revs`` revolutions of the reference rotor (default: the base
        period of all rotors — 1 rev for one rotor, 5 for ratio 1.4 — repeated
        to cover at least 10 reference revolutions)."""
        if n_revs is None:
            n_revs = base_period_revolutions(self.speed_ratios)
            n_revs *= int(np.ceil(10 / n_revs))
        return self.last_revolutions(n_revs)

    def at_constant_speed(self, rel: float = 0.01) -> bool:
        """Whether the speed stays within ``rel`` of its mean over this record (call it
        on :meth:`steady_state`): only then are its lines a steady state, not a ramp's."""
        s = self.speed
        return bool(s.size and float(np.ptp(s)) <= rel * max(float(np.mean(s)), 1e-12))

    def _slice(self, keep: np.ndarray) -> TimeResponse:
        return replace(self, t=self.t[keep], speed=self.speed[keep], theta=self.theta[keep],
                       outputs=self.outputs[keep], contact=self.contact[keep])

    # ------------------------------------------------------------ spectra
    def spectrum(self, channels: list[str] | None = None, window: str = "hann") -> Spectrum:
        """Amplitude spectrum of the channels (all by default), rows as given."""
        names = channels or self.output_names
        x = np.stack([self.channel(c) for c in names])
        return amplitude_spectrum(x, self.fs, window=window)

    def node_lines(self, node: str | int, n_lines: int = 6, min_relative: float = 0.01,
                   window: str = "hann") -> list[dict]:
        """Leading lines of a node's x/y spectrum: the peaks of the combined
        amplitude, each with the x and y amplitudes at that frequency."""
        s = self.spectrum([f"{node}:x", f"{node}:y"], window=window)
        lines = leading_lines(s, n_lines=n_lines, min_relative=min_relative)
        out = []
        for ln in lines:
            ax = leading_lines(_near(s, 0, ln.frequency_hz), 1, 0.0)
            ay = leading_lines(_near(s, 1, ln.frequency_hz), 1, 0.0)
            out.append({"frequency_rad_s": ln.frequency_rad_s,
                        "x_amplitude": ax[0].amplitude if ax else 0.0,
                        "y_amplitude": ay[0].amplitude if ay else 0.0})
        return out

    def summary(self, nodes: list[str] | None = None, n_lines: int = 6) -> dict:
        """JSON-ready summary: per node max radius and leading spectral lines."""
        nodes = nodes or self.nodes
        return {str(nd): {"max_radius": self.max_radius(nd),
                          "spectrum": self.node_lines(nd, n_lines=n_lines)} for nd in nodes}

    # --------------------------------------------------------------- plots
    def plot(self, node: str | int, path: str | None = None, title: str | None = None,
             clearance_m: float | None = None):
        """Trace (envelope and zoom), orbit and spectrum of a node (see ``plots.time``);
        ``clearance_m`` draws the clearance circle on the orbit."""
        from rotor_twin.plots.time import plot_time_response

        return plot_time_response(self, node, path=path, title=title, clearance_m=clearance_m)


def _near(s: Spectrum, row: int, f_hz: float, half_width_bins: int = 3) -> Spectrum:
    """Single channel of a spectrum restricted to a few bins around ``f_hz``."""
    k = round(f_hz / s.resolution_hz)
    amp = np.zeros(s.amplitude.shape[-1])
    lo, hi = max(k - half_width_bins, 0), min(k + half_width_bins + 1, amp.size)
    amp[lo:hi] = s.amplitude[row, lo:hi]
    return Spectrum(s.frequency_hz, amp, s.window, s.fs, s.n_samples)


def base_period_revolutions(ratios: np.ndarray, max_den: int = 50) -> int:
    """Reference revolutions in one common period of all rotors (ratios as
    fractions p/q: the base frequency is Ω/lcm(q)·gcd...; 5 for 1 and 1.4)."""
    from fractions import Fraction
    from math import gcd, lcm

    fr = [Fraction(float(r)).limit_denominator(max_den) for r in ratios]
    den = lcm(*[f.denominator for f in fr])
    nums = [int(f * den) for f in fr]
    g = 0
    for v in nums:
        g = gcd(g, v)
    return den // max(g, 1)
