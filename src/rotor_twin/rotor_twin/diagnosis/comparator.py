"""Comparator: measured window features vs the healthy twin → fault flags.

Each settled window gets a confidence (0..1) per fault kind from soft thresholds on
its features (signatures and reasoning in docs/diagnosis.md); flags are raised after
``raise_windows`` consecutive windows above ``raise_confidence`` and cleared after
``clear_windows`` below ``clear_confidence`` (hysteresis). Windows are ignored while
the speed is changing and for a settling time after it has become steady, so the
transient of a speed change is not read as a fault. Levels follow
diagnostic_msgs/DiagnosticStatus: OK 0, WARN 1, ERROR 2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from rotor_twin.diagnosis.features import FeatureSet, SyncPrediction
from rotor_twin.records import ERROR, OK, WARN, FaultFlag

__all__ = ["ERROR", "KINDS", "OK", "WARN", "Comparator", "ComparatorConfig",
           "DiagnosticSummary", "FaultFlag"]

KINDS = ("rub", "crack", "oil_whirl", "oil_whip", "sync_change")


@dataclass
class ComparatorConfig:
    """Settling, hysteresis and signature thresholds.

    Ramps ``(lo, hi)``: a feature scores 0 at ``lo`` and 1 at ``hi`` (linear between).
    Ratios are of semi-major axes of each order's ellipse to 1×'s.
    """

    speed_tolerance: float = 0.01  # relative speed spread / change that counts as steady
    settle_time_s: float = 0.5
    settle_revs: float = 32.0
    raise_confidence: float = 0.5
    clear_confidence: float = 0.25
    raise_windows: int = 2
    clear_windows: int = 3
    error_confidence: float = 0.8
    prediction_speed_tolerance: float = 0.01
    sync_deviation: tuple[float, float] = (0.10, 0.30)  # |X1 - X1_pred| / |X1_pred|
    ratio_2x: tuple[float, float] = (0.03, 0.12)
    ratio_3x: tuple[float, float] = (0.02, 0.08)
    high_harmonics: tuple[float, float] = (0.01, 0.05)  # orders 4..10 over 1×
    contact_fraction: tuple[float, float] = (0.05, 0.30)  # orbit at/over the clearance
    rub_departure_weight: float = 0.95  # 1× departure as rub evidence, given contact
    flat_fraction: tuple[float, float] = (0.05, 0.20)  # dwell at max radius beyond 1×'s
    dominance_2x_over_3x: tuple[float, float] = (1.5, 3.0)
    subsync_ratio: tuple[float, float] = (0.05, 0.20)
    backward_1x: tuple[float, float] = (0.10, 0.30)  # rise of |X_b|/|X_f| at 1×
    whirl_band: tuple[float, float] = (0.38, 0.49)  # orders of oil whirl
    locked_order_tolerance: float = 0.015  # |order - 1/2 or 1/3| for rub sub-harmonics
    natural_frequencies_rad_s: tuple[float, ...] = ()
    critical_speeds_rad_s: tuple[float, ...] = ()
    whip_frequency_tolerance: float = 0.05
    half_critical_tolerance: float = 0.08
    lock_speed_change: float = 0.05  # speed change over which a locked sub-sync is judged
    lock_frequency_tolerance: float = 0.02


@dataclass
class DiagnosticSummary:
    """DiagnosticStatus-like summary: worst level, a message and key/values."""

    level: int
    message: str
    values: dict[str, str] = field(default_factory=dict)


@dataclass
class _KindState:
    above: int = 0
    below: int = 0
    streak_start: float = math.nan
    flag: FaultFlag | None = None


def _ramp(v: float, lohi: tuple[float, float]) -> float:
    lo, hi = lohi
    if not np.isfinite(v):
        return 0.0
    return float(np.clip((v - lo) / (hi - lo), 0.0, 1.0))


def _noisy_or(*terms: float) -> float:
    p = 1.0
    for t in terms:
        p *= 1.0 - float(np.clip(t, 0.0, 1.0))
    return 1.0 - p


def _um(v: float) -> str:
    return f"{v * 1e6:.2f} um"


def _cx(v: complex) -> str:
    return f"{abs(v) * 1e6:.2f} um @ {math.degrees(math.atan2(v.imag, v.real)):.1f} deg"


class Comparator:
    """Stateful comparator for one plane; feed it one ``FeatureSet`` per window."""

    def __init__(self, config: ComparatorConfig | None = None) -> None:
        self.config = config or ComparatorConfig()
        self._ref_speed: float | None = None
        self._steady_since: float = math.nan
        self._settled = False
        self._state = {k: _KindState() for k in KINDS}
        self._subsync_history: list[tuple[float, float]] = []  # (speed, frequency) settled
        self.last_scores: dict[str, float] = {}
        self.last_evidence: dict[str, dict[str, str]] = {}
        self._last_time = math.nan

    # ------------------------------------------------------------------ public
    @property
    def flags(self) -> list[FaultFlag]:
        """Currently active flags."""
        return [_snapshot(s.flag) for s in self._state.values()
                if s.flag is not None and s.flag.active]

    @property
    def settled(self) -> bool:
        """Whether the last window was past the settling period."""
        return self._settled

    def update(
        self, window_features: FeatureSet, prediction: SyncPrediction | None = None
    ) -> list[FaultFlag]:
        """Take one window; return the active flags plus any cleared by this window.

        ``prediction`` is the healthy steady-state 1× at this plane for the window's
        speed (ignored when its speed differs by more than the tolerance).
        """
        f = window_features
        cfg = self.config
        self._last_time = f.t_end_s
        if not self._track_speed(f):
            self._settled = False
            return self.flags
        self._settled = True
        if prediction is not None and abs(prediction.speed_rad_s - f.speed_rad_s) > (
                cfg.prediction_speed_tolerance * f.speed_rad_s):
            prediction = None
        scores, evidence = self.score(f, prediction)
        self.last_scores, self.last_evidence = scores, evidence
        if f.subsync_ratio >= cfg.subsync_ratio[0]:
            self._subsync_history.append((f.speed_rad_s, f.subsync_frequency_rad_s))
            self._subsync_history = self._subsync_history[-64:]
        out = []
        for kind in KINDS:
            fl = self._hysteresis(kind, scores[kind], evidence[kind], f)
            if fl is not None:
                out.append(fl)
        return out

    def status(self) -> DiagnosticSummary:
        """Worst level over the active flags, for /diagnostics."""
        flags = self.flags
        if not flags:
            msg = "OK" if self._settled else "settling after speed change"
            vals = {"settled": str(self._settled)}
            if self._ref_speed is not None:
                vals["speed_rad_s"] = f"{self._ref_speed:.2f}"
            return DiagnosticSummary(OK, msg, vals)
        worst = max(flags, key=lambda x: (x.level, x.confidence))
        msg = "; ".join(fl.message for fl in sorted(flags, key=lambda x: -x.confidence))
        vals = {f"{fl.kind}.confidence": f"{fl.confidence:.2f}" for fl in flags}
        vals["settled"] = str(self._settled)
        return DiagnosticSummary(worst.level, msg, vals)

    # ------------------------------------------------------------------ settling
    def _track_speed(self, f: FeatureSet) -> bool:
        cfg = self.config
        steady = f.speed_spread <= cfg.speed_tolerance
        changed = (self._ref_speed is None or
                   abs(f.speed_rad_s - self._ref_speed) > cfg.speed_tolerance * self._ref_speed)
        if not steady:
            self._ref_speed = f.speed_rad_s
            self._steady_since = f.t_end_s
            return False
        if changed:
            self._ref_speed = f.speed_rad_s
            self._steady_since = f.t_start_s
        elapsed = f.t_start_s - self._steady_since
        revs = elapsed * f.speed_rad_s / (2 * math.pi)
        return elapsed >= cfg.settle_time_s and revs >= cfg.settle_revs

    # ------------------------------------------------------------------ scoring
    def score(
        self, f: FeatureSet, prediction: SyncPrediction | None = None
    ) -> tuple[dict[str, float], dict[str, dict[str, str]]]:
        """Confidence per kind for one window, with the evidence behind each."""
        cfg = self.config
        a1 = f.major(1.0)
        r2, r3 = f.ratio(2.0), f.ratio(3.0)
        hi = f.high_harmonics_m / max(a1, 1e-300)
        contact = f.contact_fraction
        s2, s3 = _ramp(r2, cfg.ratio_2x), _ramp(r3, cfg.ratio_3x)
        s_hi = _ramp(hi, cfg.high_harmonics)
        s_contact = _ramp(contact, cfg.contact_fraction)
        s_flat = _ramp(f.flat_fraction, cfg.flat_fraction)
        s_sub = _ramp(f.subsync_ratio, cfg.subsync_ratio)
        o = f.subsync_order
        forward_sub = o > 0
        locked_half = min(abs(abs(o) - 0.5), abs(abs(o) - 1 / 3)) <= cfg.locked_order_tolerance
        s_dom = _ramp(r2 / max(r3, 1e-300), cfg.dominance_2x_over_3x)
        j1 = f._j(1.0)
        back_ratio = abs(f.backward[j1]) / max(abs(f.forward[j1]), 1e-300)

        ev_common: dict[str, str] = {
            "speed_rad_s": f"{f.speed_rad_s:.2f}",
            "1x_measured_x": _cx(complex(f.x[j1])), "1x_measured_y": _cx(complex(f.y[j1])),
        }
        s_dev = 0.0
        s_back = 0.0
        if prediction is not None:
            meas = np.array([f.x[j1], f.y[j1]])
            pred = np.array([prediction.x, prediction.y])
            dev = float(np.linalg.norm(meas - pred) / max(np.linalg.norm(pred), 1e-300))
            s_dev = _ramp(dev, cfg.sync_deviation)
            pb = abs(prediction.backward) / max(abs(prediction.forward), 1e-300)
            s_back = _ramp(back_ratio - pb, cfg.backward_1x)
            ev_common.update({
                "1x_expected_x": _cx(prediction.x), "1x_expected_y": _cx(prediction.y),
                "1x_deviation": f"{dev:.3f} (thresholds {cfg.sync_deviation[0]:g}.."
                                f"{cfg.sync_deviation[1]:g})",
                "1x_major_measured_vs_expected": f"{_um(a1)} vs {_um(prediction.major_m)}",
            })
        else:
            ev_common["1x_expected"] = "no healthy prediction for this speed"

        def crossed(name: str, value: float, lohi: tuple[float, float]) -> dict[str, str]:
            if np.isfinite(value) and value >= lohi[0]:
                return {name: f"{value:.4g} > {lohi[0]:g} (full at {lohi[1]:g})"}
            return {}

        # --- rub. Reaching the clearance is necessary, not sufficient: the healthy model
        # has no seal, so an orbit over the clearance that matches the healthy prediction
        # says only that the prediction would touch the seal. A rub needs, on top, what
        # the contact does to the motion: a 1× departure from the healthy prediction
        # (amplitude and/or phase), rub harmonics (3×, 4-10×, 2× with 3×, ½×/⅓× locked)
        # or a truncated (flattened) orbit. Without a known clearance only those effects
        # count (docs/diagnosis.md, "Rub rule").
        s_lock = s_sub * float(locked_half)
        s_3r = s3 * (1.0 - s_dom)  # 3× comparable to 2×
        s_2r = s2 * s3  # 2× together with 3× (a crack's 2× comes without 3×)
        effect = _noisy_or(0.8 * s_flat, 0.6 * s_hi, 0.5 * s_3r, 0.4 * s_lock, 0.4 * s_2r)
        if np.isfinite(contact):  # clearance known at this plane
            rub = s_contact * _noisy_or(cfg.rub_departure_weight * s_dev,
                                        0.3 * s_back, effect)
        else:
            rub_sign = max(s_flat, s_hi, s_3r, s_lock)
            rub = _noisy_or(effect, 0.5 * s_dev * rub_sign, 0.3 * s_back * rub_sign)
        ev_rub = dict(ev_common)
        ev_rub |= crossed("contact_fraction", contact, cfg.contact_fraction)
        ev_rub |= crossed("orbit_flat_fraction", f.flat_fraction, cfg.flat_fraction)
        ev_rub |= crossed("high_harmonics_4_10x_over_1x", hi, cfg.high_harmonics)
        ev_rub |= crossed("3x_over_1x", r3, cfg.ratio_3x)
        ev_rub |= crossed("2x_over_1x", r2, cfg.ratio_2x)
        if s_lock > 0:
            ev_rub["subsync_locked_order"] = f"{o:+.3f} (1/2 or 1/3 of running speed)"
        if f.max_radius_m > 0 and np.isfinite(contact):
            ev_rub["orbit_max_radius"] = _um(f.max_radius_m)
            if s_contact > 0 and rub < cfg.raise_confidence:
                ev_rub["rub_rule"] = ("orbit at the clearance but it matches the healthy "
                                      "prediction and shows no rub harmonics: not a rub")

        # --- breathing crack: 2× dominant over 3×, no contact, inner loops, 2× resonance
        near_half = any(abs(f.speed_rad_s - 0.5 * wc) <= cfg.half_critical_tolerance * 0.5 * wc
                        for wc in cfg.critical_speeds_rad_s)
        s_loops = float(np.clip(f.inner_loops_per_rev, 0.0, 1.0))
        base = s2 * (1.0 - s_contact) * (1.0 - s_flat) * (1.0 - 0.8 * s_hi) * (0.4 + 0.6 * s_dom)
        crack = _noisy_or(base, 0.3 * s_loops * base, 0.3 * float(near_half) * base,
                          0.2 * s_dev * base)
        crack *= 1.0 - 0.8 * s_lock
        ev_crack = dict(ev_common)
        ev_crack |= crossed("2x_over_1x", r2, cfg.ratio_2x)
        ev_crack["2x_over_3x"] = f"{r2 / max(r3, 1e-300):.3g} (2× dominant above "\
                                 f"{cfg.dominance_2x_over_3x[0]:g})"
        ev_crack["2x_measured"] = _um(f.major(2.0))
        if s_loops > 0:
            ev_crack["orbit_inner_loops_per_rev"] = f"{f.inner_loops_per_rev:.2f}"
        if near_half:
            ev_crack["near_half_critical"] = "speed within tolerance of a critical speed / 2"

        # --- oil whirl / whip: forward sub-synchronous line
        lo, hi_b = cfg.whirl_band
        in_band = lo <= o <= hi_b
        f_sub = f.subsync_frequency_rad_s
        nat = any(abs(f_sub - wn) <= cfg.whip_frequency_tolerance * wn
                  for wn in cfg.natural_frequencies_rad_s)
        locked = self._frequency_locked(f.speed_rad_s, f_sub)
        whip_hint = forward_sub and o < hi_b and (nat or locked or (0 < o < lo))
        fluid = s_sub * float(forward_sub) * (1.0 - float(locked_half)) * (1.0 - max(
            s_contact, s_flat))
        whirl = fluid * float(in_band and not whip_hint)
        whip = fluid * float(whip_hint)
        ev_fluid = dict(ev_common)
        ev_fluid |= crossed("subsync_over_1x", f.subsync_ratio, cfg.subsync_ratio)
        whirl_dir = "forward" if forward_sub else "backward"
        ev_fluid["subsync_order"] = f"{o:+.3f} x running speed ({whirl_dir})"
        ev_fluid["subsync_frequency_rad_s"] = f"{f_sub:.2f}"
        ev_whip = dict(ev_fluid)
        if nat:
            ev_whip["near_natural_frequency"] = "within tolerance of a natural frequency"
        if locked:
            ev_whip["frequency_locked"] = "sub-sync frequency constant while speed changed"

        # --- 1× change without a fault signature (e.g. unbalance change)
        sync = s_dev * (1.0 - max(rub, crack, whirl, whip))
        ev_sync = dict(ev_common)

        scores = {"rub": rub, "crack": crack, "oil_whirl": whirl, "oil_whip": whip,
                  "sync_change": sync}
        evidence = {"rub": ev_rub, "crack": ev_crack, "oil_whirl": ev_fluid,
                    "oil_whip": ev_whip, "sync_change": ev_sync}
        return scores, evidence

    def _frequency_locked(self, speed: float, f_sub: float) -> bool:
        cfg = self.config
        for w_old, f_old in self._subsync_history:
            if abs(speed - w_old) >= cfg.lock_speed_change * w_old and f_old > 0 and abs(
                    f_sub - f_old) <= cfg.lock_frequency_tolerance * f_old:
                return True
        return False

    # ------------------------------------------------------------------ hysteresis
    def _hysteresis(self, kind: str, conf: float, ev: dict[str, str],
                    f: FeatureSet) -> FaultFlag | None:
        cfg = self.config
        st = self._state[kind]
        active = st.flag is not None and st.flag.active
        if conf >= cfg.raise_confidence:
            if st.above == 0:
                st.streak_start = f.t_start_s
            st.above += 1
            st.below = 0
        elif conf < cfg.clear_confidence:
            st.below += 1
            st.above = 0
        else:
            st.above = 0
            st.below = 0
        if not active and st.above >= cfg.raise_windows:
            st.flag = FaultFlag(kind, f.plane, WARN, conf, "", ev, st.streak_start, True)
            active = True
        if active:
            fl = st.flag
            if st.below >= cfg.clear_windows:
                fl.active = False
                fl.level = OK
                fl.confidence = conf
                fl.message = f"{kind} at {f.plane}: cleared"
                return _snapshot(fl)
            if conf >= cfg.clear_confidence:
                fl.confidence = conf
                fl.evidence = ev
            fl.level = ERROR if fl.confidence >= cfg.error_confidence else WARN
            fl.message = _MESSAGES[kind].format(plane=f.plane, conf=fl.confidence)
            return _snapshot(fl)
        return None


def _snapshot(fl: FaultFlag) -> FaultFlag:
    """A copy, so the flags returned by one update do not change with later ones."""
    return replace(fl, evidence=dict(fl.evidence))


_MESSAGES = {
    "rub": "rub suspected at {plane} (confidence {conf:.2f}): contact signature",
    "crack": "breathing crack suspected at {plane} (confidence {conf:.2f}): 2x growth",
    "oil_whirl": "oil whirl at {plane} (confidence {conf:.2f}): forward sub-synchronous line",
    "oil_whip": "oil whip at {plane} (confidence {conf:.2f}): sub-synchronous line locked at "
                "a natural frequency",
    "sync_change": "1x departs from the healthy model at {plane} (confidence {conf:.2f})",
}
