"""Comparator: measured windows vs the healthy model → fault flags with kind and location.

Per window (all measurement planes together):

1. **Residual** (:mod:`rotor_twin.diagnosis.residuals`): measured order content minus the
   healthy model's at the window's own speed profile, in units of its uncertainty (noise
   floor of the window, model uncertainty of 1×).
2. **Detection**: per order group (1×, ½×, 2×, 3×, 4–10×, the strongest sub-synchronous
   line) a test against that uncertainty at a level set by the design false-alarm rate
   (``false_alarms_per_hour`` over the windows an hour at the maximum speed gives):
   nothing about the machine, the speed or the fault is tuned.
3. **Attribution**: each candidate explanation — unbalance change at any node
   (``sync_change``), rub at each plane with a known clearance, breathing crack at each
   candidate element, oil whirl/whip at each oil film — is fitted to the residual with the
   model's own signature of it (:mod:`rotor_twin.diagnosis.signatures`); the cost of each
   is its remaining misfit (with the signature's relative uncertainty) plus a BIC
   penalty per fitted number. The confidence of a kind is its posterior probability among
   the explanations (locations of one kind share the kind's prior); the best-fitting
   candidate of the kind is the location and its fitted size says how large the fault
   would have to be.
4. **Hysteresis**: a flag is raised after ``raise_windows`` consecutive windows at or above
   ``raise_confidence`` and cleared after ``clear_windows`` below ``clear_confidence``
   (levels: OK 0, WARN 1, ERROR 2 at ``error_confidence``, as DiagnosticStatus).

Windows during speed ramps are scored like steady ones: the healthy reference follows the
window's speed profile. A sub-synchronous line counts as whirl only if it persists: a free
vibration left by a speed change or an impact decays at the model's modal rate.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np
from scipy import special

from rotor_twin.diagnosis.candidates import (
    Candidates,
    FilmCandidate,
    candidates_from_model,
    with_threshold,
)
from rotor_twin.diagnosis.features import TRACKED_ORDERS, FeatureSet, SyncPrediction
from rotor_twin.diagnosis.reference import HealthyReference
from rotor_twin.diagnosis.residuals import Residual, window_residual
from rotor_twin.diagnosis.severity import SeverityEstimator, SeverityRequest
from rotor_twin.diagnosis.signatures import (
    CRACK_ORDERS,
    SignatureBank,
    SpeedSignatures,
    crack_depth_from_scale,
)
from rotor_twin.model.assembly import RotorModel
from rotor_twin.records import ERROR, OK, WARN, FaultFlag, Severity

__all__ = ["ERROR", "KINDS", "OK", "WARN", "Assessment", "Comparator", "ComparatorConfig",
           "DiagnosticSummary", "FaultFlag", "SpeedSignatures"]

KINDS = ("rub", "crack", "oil_whirl", "oil_whip", "sync_change")
GROUPS = ("1x", "0.5x", "2x", "3x", "4-10x", "subsync")
#: groups whose uncertainty is the window's own noise floor: their evidence adds up over
#: independent (non-overlapping) windows, so a weak persistent line (a shallow crack's 2×)
#: is tested over 1, 2 and 4 of them (each test at a third of the group level). Not 1×
#: (its uncertainty is the model's, the same in every window) nor the sub-synchronous
#: line (a maximum over bins).
ACCUMULATED = ("0.5x", "2x", "3x", "4-10x")
SPANS = (1, 2, 4)
MONITOR_LEVEL = 1e-3  # loose per-group level of the self-calibration count
_N_PHI = 72


@dataclass
class ComparatorConfig:
    """Hysteresis, design false-alarm rate and model uncertainties (no signature ratios:
    thresholds follow from the noise and the model)."""

    raise_confidence: float = 0.5
    clear_confidence: float = 0.25
    raise_windows: int = 2
    clear_windows: int = 3
    error_confidence: float = 0.8
    false_alarms_per_hour: float = 0.01  # design rate of one window passing a test
    window_step_revs: int = 16  # window advance assumed for the design rate
    model_uncertainty: float = 0.01  # relative (1σ) uncertainty of the healthy 1× and leakage
    signature_uncertainty: float = 0.25  # relative uncertainty of a fitted fault signature
    clearance_tolerance: float = 0.05  # the orbit must reach (1 − tol) × a known clearance
    max_friction: float = 0.6  # largest friction a rub fit may show (Im c / Re c)
    whirl_band: tuple[float, float] = (0.35, 0.5)  # fluid whirl orders (no film model)
    whirl_ratio_tolerance: float = 0.06  # around an oil film's linearised whirl ratio
    transient_decay_fraction: float = 0.5  # a line decaying at ≥ this × a free mode's rate
    lock_speed_change: float = 0.05  # speed change over which a locked line is judged
    lock_frequency_tolerance: float = 0.02


@dataclass
class DiagnosticSummary:
    """DiagnosticStatus-like summary: worst level, a message and key/values."""

    level: int
    message: str
    values: dict[str, str] = field(default_factory=dict)


@dataclass
class Assessment:
    """One window's verdict: confidence, location and evidence per kind."""

    t_start_s: float
    t_end_s: float
    speed_rad_s: float
    scores: dict[str, float]
    locations: dict[str, str]
    evidence: dict[str, dict[str, str]]
    significant: dict[str, bool]
    group_sigma: dict[str, float]
    residual: Residual | None = None


@dataclass
class _KindState:
    above: int = 0
    below: int = 0
    streak_start: float = math.nan
    flag: FaultFlag | None = None


def _um(v: float) -> str:
    return f"{v * 1e6:.2f} um"


def _cx(v: complex) -> str:
    return f"{abs(v) * 1e6:.2f} um @ {math.degrees(math.atan2(v.imag, v.real)):.1f} deg"


def _sigma_of(chi2: float, dof: int) -> float:
    """Significance of a χ² value as a one-sided normal deviate."""
    p = float(special.gammaincc(0.5 * dof, 0.5 * chi2))
    return float(-special.ndtri(max(p, 1e-300))) if p < 0.5 else 0.0


class Comparator:
    """Model-based comparator over all measurement planes of a rotor.

    ``planes``: the tracker's planes (each with its model ``node``); features of one window
    may arrive plane by plane (:meth:`update` buffers until the window is complete).
    ``model_faults``: nonlinear elements that belong to the healthy machine (e.g. its
    oil-film bearing; rotor-file names or fault objects): the healthy reference is then
    harmonic balance (see :class:`~rotor_twin.diagnosis.reference.HealthyReference`).
    """

    def __init__(self, model: RotorModel, planes: list, config: ComparatorConfig | None = None,
                 candidates: Candidates | None = None, orders: tuple[float, ...] = TRACKED_ORDERS,
                 model_faults: list | None = None,
                 severity_fit: Callable[[SeverityRequest], Severity] | None = None) -> None:
        self.config = config or ComparatorConfig()
        self.model = model
        self.planes = list(planes)
        if any(getattr(p, "node", None) is None for p in self.planes):
            raise ValueError("every plane needs its model node (PlaneSpec.node)")
        self.plane_names = [p.name for p in self.planes]
        self.orders = tuple(float(o) for o in orders)
        self.reference = HealthyReference(model, [p.node for p in self.planes],
                                          model_faults=model_faults)
        # (an oil film's whirl threshold is found when a line first needs it: start-up cost)
        self.candidates = (candidates if candidates is not None
                           else candidates_from_model(model, film_thresholds=False))
        self._films: dict[str, FilmCandidate] = {}
        self.bank = SignatureBank(model, self.reference, self.candidates, self.orders)
        cfg = self.config
        windows_per_hour = 3600.0 * model.max_speed_rad_s / (2 * math.pi * cfg.window_step_revs)
        self.window_level = cfg.false_alarms_per_hour / windows_per_hour
        self.group_level = self.window_level / len(GROUPS)
        self._state = {k: _KindState() for k in KINDS}
        self._pending: dict[float, dict[str, FeatureSet]] = {}
        self._last_line: tuple | None = None  # (t_mid, order, amplitude, speed, significant)
        self._line_history: list[tuple[float, float]] = []  # (speed, line frequency)
        self._chi_history: list[tuple[float, float, dict[str, float]]] = []  # t0, t1, χ²
        self.last_scores: dict[str, float] = {}
        self.last_evidence: dict[str, dict[str, str]] = {}
        self.last: Assessment | None = None
        self._settled = False
        # self-calibration: how often a scored window passes a loose monitor level; with
        # the uncertainties right that is MONITOR_LEVEL per group per healthy window
        self.windows_scored = 0
        self.monitor_exceedances = 0
        # severity of raised rub / crack flags (diagnosis.severity; only with a
        # ``severity_fit``, e.g. estimation.flag_severity.fit_severity): the requests the last
        # update registered (new raises) and those it made due (run them: SeverityRequest.run)
        self.severity = (SeverityEstimator(model, self.planes, severity_fit)
                         if severity_fit is not None else None)
        self.severity_requested: list[SeverityRequest] = []
        self.severity_due: list[SeverityRequest] = []

    # ------------------------------------------------------------------ public
    @property
    def flags(self) -> list[FaultFlag]:
        """Currently active flags."""
        return [_snapshot(s.flag) for s in self._state.values()
                if s.flag is not None and s.flag.active]

    @property
    def settled(self) -> bool:
        """Whether the last window was scored (every complete window is)."""
        return self._settled

    @property
    def design_false_alarms_per_hour(self) -> float:
        return self.config.false_alarms_per_hour

    def calibration(self) -> dict[str, float]:
        """The comparator's own check of its noise model on the windows it has scored:
        the fraction of windows in which some group passed the loose monitor level
        (expected ``len(GROUPS) × MONITOR_LEVEL`` on a healthy machine), and the false-alarm
        rate per hour the design level implies."""
        n = max(self.windows_scored, 1)
        return {"windows": float(self.windows_scored),
                "monitor_exceedance_fraction": self.monitor_exceedances / n,
                "monitor_expected_fraction": len(GROUPS) * MONITOR_LEVEL,
                "design_false_alarms_per_hour": self.config.false_alarms_per_hour}

    def update(self, features: FeatureSet | list[FeatureSet],
               prediction: SyncPrediction | None = None) -> list[FaultFlag]:
        """Take the features of one plane (or all planes) of a window; once every plane
        of that window is in, score it and return the active flags plus any cleared by
        it (an empty list while the window is incomplete). ``prediction`` is accepted for
        the node's interface and not needed: the healthy model is evaluated here."""
        feats = features if isinstance(features, list) else [features]
        out: list[FaultFlag] = []
        self.severity_requested, self.severity_due = [], []
        for f in feats:
            key = round(f.t_start_s, 6)
            slot = self._pending.setdefault(key, {})
            slot[f.plane] = f
            if all(n in slot for n in self.plane_names):
                del self._pending[key]
                out = self._process([slot[n] for n in self.plane_names])
        # windows that can no longer complete (a plane skipped them) are dropped
        if len(self._pending) > 4:
            for k in sorted(self._pending)[:-4]:
                del self._pending[k]
        return out

    def assess(self, features: list[FeatureSet]) -> Assessment:
        """Score one complete window (no hysteresis, no state change but the line memory)."""
        res = window_residual(features, self.reference, self.orders,
                              self.config.model_uncertainty)
        return self._assess(res, self.bank)

    def status(self) -> DiagnosticSummary:
        """Worst level over the active flags, for /diagnostics."""
        flags = self.flags
        if not flags:
            cal = self.calibration()
            vals = {"settled": str(self._settled),
                    "design_false_alarms_per_hour": f"{self.config.false_alarms_per_hour:g}",
                    "monitor_exceedance": f"{cal['monitor_exceedance_fraction']:.4f} of "
                                          f"{int(cal['windows'])} windows (expected "
                                          f"{cal['monitor_expected_fraction']:.4f})"}
            if self.last is not None:
                vals["speed_rad_s"] = f"{self.last.speed_rad_s:.2f}"
            return DiagnosticSummary(OK, "OK", vals)
        worst = max(flags, key=lambda x: (x.level, x.confidence))
        msg = "; ".join(fl.message for fl in sorted(flags, key=lambda x: -x.confidence))
        vals = {f"{fl.kind}.confidence": f"{fl.confidence:.2f}" for fl in flags}
        vals.update({f"{fl.kind}.location": fl.plane for fl in flags})
        vals["settled"] = str(self._settled)
        return DiagnosticSummary(worst.level, msg, vals)

    # ------------------------------------------------------------------ processing
    def _process(self, features: list[FeatureSet]) -> list[FaultFlag]:
        a = self.assess(features)
        self.last = a
        self._settled = True
        self.last_scores = a.scores
        self.last_evidence = a.evidence
        out = []
        for kind in KINDS:
            was = self._state[kind].flag is not None and self._state[kind].flag.active
            fl = self._hysteresis(kind, a)
            if fl is not None:
                out.append(fl)
                if fl.active and not was and self.severity is not None:
                    req = self.severity.request(fl, a.t_end_s)
                    if req is not None:
                        self.severity_requested.append(req)
        if self.severity is not None:
            self.severity_due = self.severity.add(features,
                                                  [f for f in out if not f.active])
        return out

    # ------------------------------------------------------------------ scoring
    def _assess(self, res: Residual, bank: SignatureBank) -> Assessment:
        cfg = self.config
        orders = self.orders
        y = res.y
        j1 = res.order_index(1.0)
        groups = {"1x": [j1], "0.5x": [res.order_index(0.5)], "2x": [res.order_index(2.0)],
                  "3x": [res.order_index(3.0)],
                  "4-10x": [res.order_index(o) for o in orders if 4.0 <= o <= 10.0]}
        # --- detection per group (1×: model-uncertainty dominated, χ² of |y|²; others:
        # F tests against the window's own floor, as χ² equivalents)
        chi_g, dof_g, sig_g = {}, {}, {}
        for g, idx in groups.items():
            if g == "1x":
                c = 2.0 * float(np.sum(np.abs(y[idx]) ** 2))
            else:
                c = float(np.sum(res.chi2_equiv[idx]))
            chi_g[g], dof_g[g] = c, 2 * y.shape[1] * len(idx)
        chi_g["subsync"], dof_g["subsync"] = res.sub_chi2, 2
        significant = {g: bool(special.gammaincc(0.5 * dof_g[g], 0.5 * chi_g[g])
                               < self.group_level / (len(SPANS) if g in ACCUMULATED else 1))
                       for g in GROUPS}
        for g, (c, d) in self._accumulated(res, chi_g, dof_g).items():
            if special.gammaincc(0.5 * d, 0.5 * c) < self.group_level / len(SPANS):
                significant[g] = True
        for g in GROUPS:
            sig_g[g] = _sigma_of(chi_g[g], dof_g[g])
        self.windows_scored += 1
        self.monitor_exceedances += any(
            special.gammaincc(0.5 * dof_g[g], 0.5 * chi_g[g]) < MONITOR_LEVEL for g in GROUPS)
        if not any(significant.values()):  # nothing to explain: no fits (most windows)
            self._line_verdict(res)
            ev = self._common_evidence(res, sig_g, significant)
            return Assessment(res.t_start_s, res.t_end_s, res.speed_rad_s,
                              dict.fromkeys(KINDS, 0.0), {}, {k: dict(ev) for k in KINDS},
                              significant, sig_g, res)
        sig = bank.at(res.speed_rad_s)
        kappa = math.log(2.0 * y.size)  # BIC penalty per real parameter
        eps = cfg.signature_uncertainty

        def misfit(yk: np.ndarray, fit: np.ndarray) -> float:
            """−2 ln L of values ``yk`` (normalised) given the fitted signature ``fit``."""
            infl = 1.0 + (eps * np.abs(fit)) ** 2
            return float(np.sum(2.0 * np.abs(yk - fit) ** 2 / infl + 2.0 * np.log(infl)))

        base = {k: 2.0 * float(np.sum(np.abs(y[k]) ** 2)) for k in range(len(orders))}
        total0 = sum(base.values())
        line_sig = significant["subsync"]
        line_chi = res.sub_chi2 if line_sig else 0.0
        J0 = total0 + line_chi
        cost: dict[str, list[tuple[float, str, dict[str, str]]]] = {k: [] for k in KINDS}
        sigma = res.sigma
        ev_common = self._common_evidence(res, sig_g, significant)

        # --- unbalance change (sync_change) at each node: a forward 1× force
        U = sig.unbalance / sigma[j1][:, None]  # [2P, n_nodes]
        num = U.conj().T @ y[j1]
        den = np.sum(np.abs(U) ** 2, axis=0)
        ok = den > 0
        u = np.where(ok, num / np.where(ok, den, 1.0), 0.0)
        fits = U * u[None, :]  # [2P, n_nodes]
        infl = 1.0 + (eps * np.abs(fits)) ** 2
        mis = np.sum(2.0 * np.abs(y[j1][:, None] - fits) ** 2 / infl + 2.0 * np.log(infl),
                     axis=0)
        for n in np.flatnonzero(ok):
            J = J0 - base[j1] + float(mis[n]) + 2 * kappa
            unb = abs(u[n]) / max(res.speed_rad_s ** 2, 1e-300)
            ev = {"equivalent_unbalance": f"{unb * 1e3:.3g} g·m at node "
                                          f"{self.model.node_labels[n]}"}
            cost["sync_change"].append((J, f"node {self.model.node_labels[n]}", ev))

        # --- rubs at the planes with a known clearance
        plane_index = {p.node: i for i, p in enumerate(self.planes)}
        for cand in self.candidates.rubs:
            i = plane_index.get(cand.node)
            if i is not None:
                zf, zb = res.measured[j1, 2 * i], res.measured[j1, 2 * i + 1]
                radius = float(res.abs_max_radius_m[i])
                r_min = float(res.abs_min_radius_m[i])
            else:
                zf, zb = sig.healthy_nodes[cand.node]
                radius, r_min = float(abs(zf) + abs(zb)), float(abs(abs(zf) - abs(zb)))
            tol = cfg.clearance_tolerance
            contact = radius >= (1.0 - tol) * cand.clearance_m
            # always touching a full ring (never below the clearance): a circular contact
            # adds a stiffness and friction at 1x; it cannot make harmonics of its own
            intermittent = cand.partial or r_min <= (1.0 + tol) * cand.clearance_m
            ev = {"clearance": _um(cand.clearance_m),
                  "orbit_radius_max_min": f"{_um(radius)} / {_um(r_min)}"
                                          + ("" if i is not None else " (model)"),
                  "orbit_reaches_clearance": str(contact),
                  "contact": "intermittent" if intermittent else "full ring"}
            if not contact:
                continue
            ff = sig.force_f[1.0][:, cand.node] / sigma[j1]
            fb = sig.force_b[1.0][:, cand.node] / sigma[j1]
            ga = -(ff * zf + fb * zb)
            gb = -1j * (ff * zf - fb * zb)
            ab = _cone_fit(ga, gb, y[j1], cfg.max_friction)
            fit1 = ab[0] * ga + ab[1] * gb
            J = J0 - base[j1] + misfit(y[j1], fit1) + 2 * kappa
            harmonics: list[str] = []
            if intermittent:
                gain, harmonics = _free_forces(cand.node, [o for o in orders if o != 1.0],
                                               res, sig, y, sigma, base, misfit, kappa)
                J += gain
            if (intermittent and line_sig
                    and abs(abs(res.sub_order) - 1.0 / 3.0) * res.n_revs < 0.5):
                J -= line_chi - 4 * kappa  # ⅓× sub-harmonic locked to the speed
                harmonics.append("1/3x")
            c = complex(ab[0], ab[1])
            ev |= {"contact_stiffness_fitted": f"{abs(c.real):.3g} N/m (friction "
                                               f"{(c.imag / c.real if c.real > 0 else 0):.2f})",
                   "contact_force_1x": f"{abs(c) * (abs(zf) + abs(zb)):.3g} N",
                   "harmonics_at_plane": ", ".join(harmonics) or "none"}
            cost["rub"].append((J, cand.label, ev))

        # --- breathing cracks at the candidate elements: losses β_ξ ≥ β_η ≥ 0 and the
        # crack's angle φ tie every order together
        if self.candidates.cracks:
            ks = [res.order_index(o) for o in CRACK_ORDERS]
            yk = y[ks]  # [n_o, 2P]
            sk = sigma[ks]
            A = sig.crack_a / sk[None, None]  # [n_c, 2, n_o, 2P]
            B = sig.crack_b / sk[None, None]
            kk = np.array([int(o) for o in CRACK_ORDERS])
            phi = 2 * np.pi * np.arange(_N_PHI) / _N_PHI
            ea = np.exp(1j * np.outer(phi, kk - 1))  # [n_phi, n_o]
            eb = np.exp(1j * np.outer(phi, kk + 1))
            # m_d(φ) = Σ_k e^{i(k−1)φ} A_dk + e^{i(k+1)φ} B_dk for d = ξ, η; r_d = Re m_d·y,
            # G_de = Re m_d·m_e as trigonometric polynomials in φ of per-order products
            pa = np.einsum("cdok,ok->cdo", A.conj(), yk)
            pb = np.einsum("cdok,ok->cdo", B.conj(), yk)
            r = np.real(pa @ ea.conj().T + pb @ eb.conj().T)  # [n_c, 2, n_phi]
            gaa = np.einsum("cdok,ceok->cde", A.conj(), A)
            gbb = np.einsum("cdok,ceok->cde", B.conj(), B)
            gab = np.einsum("cdok,ceok->cde", A.conj(), B)
            gba = np.einsum("cdok,ceok->cde", B.conj(), A)
            e2 = np.exp(2j * phi)
            G = np.real((gaa + gbb)[:, None] + gab[:, None] * e2[None, :, None, None]
                        + gba[:, None] * np.conj(e2)[None, :, None, None])  # [n_c, n_phi, 2, 2]
            base_c = sum(base[k] for k in ks)
            X, gain = _ordered_nonneg_fits(G, np.moveaxis(r, 1, 2))  # [n_c, n_phi, 2], [..]
            best_phi = np.argmax(gain, axis=1)
            for ci, cand in enumerate(self.candidates.cracks):
                fi = int(best_phi[ci])
                sx, se = X[ci, fi]
                if sx <= 0:
                    continue
                m_phi = (ea[fi][:, None] * A[ci] + eb[fi][:, None] * B[ci])  # [2, n_o, 2P]
                fit = sx * m_phi[0] + se * m_phi[1]
                J = J0 - base_c + misfit(yk, fit) + 3 * kappa
                ev = {"crack_loss": f"{sx:.3g} / {se:.3g}",
                      "crack_angle_deg": f"{math.degrees(phi[fi]):.0f}"}
                cost["crack"].append((J, cand.label, ev))

        # --- oil whirl / whip: a persistent forward sub-synchronous line (or a ½× locked
        # to the speed) with the film's forces at its journal at every order
        line = self._line_verdict(res)
        o = abs(res.sub_order)
        line_ok = line_sig and line["forward"] and line["persistent"]
        kind = "oil_whip" if line["locked"] else "oil_whirl"
        ev_line = {"subsync_order": f"{res.sub_order:+.3f}",
                   "subsync_amplitude": _um(res.sub_amplitude_m),
                   "subsync_persistent": str(line["persistent"]),
                   "subsync_locked_frequency": str(line["locked"])}
        for film in self.candidates.films if (line_ok or significant["0.5x"]) else ():
            film = self._film(film)
            lam = film.whirl_ratio
            in_band = (abs(o - lam) <= cfg.whirl_ratio_tolerance if np.isfinite(lam)
                       else cfg.whirl_band[0] <= o < cfg.whirl_band[1])
            with_line = line_ok and (in_band or kind == "oil_whip")
            if not (with_line or significant["0.5x"]):
                continue
            J = J0 - (line_chi - 3 * kappa if with_line else 0.0)
            gain, used = _free_forces(film.node, orders, res, sig, y, sigma, base, misfit,
                                      kappa)
            ev = dict(ev_line) | {"film_forces_at": ", ".join(used) or "none"}
            cost[kind if with_line else "oil_whirl"].append((J + gain, film.label, ev))
        if not self.candidates.films and line_ok and \
                cfg.whirl_band[0] <= o < cfg.whirl_band[1]:
            cost[kind].append((J0 - line_chi + 3 * kappa, "unknown fluid film or seal",
                               dict(ev_line)))

        # --- the "unexplained" alternative: every significant group fitted freely (its
        # values, and which lines they are)
        n_free = sum(dof_g[g] + 2 for g in GROUPS if significant[g])
        J_free = J0 - sum(chi_g[g] - dof_g[g] for g in GROUPS if significant[g]) \
            + kappa * n_free

        # --- posterior over kinds (locations of one kind share its prior)
        best: dict[str, tuple[float, str, dict[str, str]]] = {}
        logw = {}
        for kind, lst in cost.items():
            if not lst:
                continue
            Js = np.array([c[0] for c in lst])
            jmin = float(Js.min())
            logw[kind] = -0.5 * jmin + math.log(np.mean(np.exp(-0.5 * (Js - jmin))))
            best[kind] = min(lst, key=lambda c: c[0])
        if "crack" in best:  # how deep (first order: an upper bound), for the best only
            J, label, ev_c = best["crack"]
            cand = next(c for c in self.candidates.cracks if c.label == label)
            el = self.model.elements[cand.element]
            zone = min(el.od_m, el.length_m) / el.length_m
            depth = crack_depth_from_scale(float(ev_c["crack_loss"].split("/")[0]), zone)
            ev_c["depth_first_order"] = f"a/D <~ {depth:.2f} (first-order upper bound)"
        logw_all = dict(logw)
        logw_all["unexplained"] = -0.5 * J_free
        mx = max(logw_all.values()) if logw_all else 0.0
        z = sum(math.exp(v - mx) for v in logw_all.values())
        post = {k: math.exp(v - mx) / z for k, v in logw_all.items()}
        need = {"rub": any(significant[g] for g in ("1x", "0.5x", "2x", "3x", "4-10x")),
                "crack": significant["2x"] or significant["3x"],
                "sync_change": significant["1x"],
                "oil_whirl": line_sig, "oil_whip": line_sig}
        scores, locations, evidence = {}, {}, {}
        for kind in KINDS:
            scores[kind] = float(post.get(kind, 0.0)) if need[kind] else 0.0
            ev = dict(ev_common)
            if kind in best:
                J, loc, ev_k = best[kind]
                locations[kind] = loc
                ev["location"] = loc
                ev |= ev_k
                ranked = sorted(cost[kind], key=lambda c: c[0])[:3]
                ev["locations_ranked"] = ", ".join(
                    f"{c[1]} (ΔJ {c[0] - ranked[0][0]:.1f})" for c in ranked)
            evidence[kind] = ev
        evidence["unexplained"] = {"posterior": f"{post.get('unexplained', 0.0):.2f}"}
        return Assessment(res.t_start_s, res.t_end_s, res.speed_rad_s, scores, locations,
                          evidence, significant, sig_g, res)

    def _accumulated(self, res: Residual, chi_g: dict[str, float], dof_g: dict[str, int]
                     ) -> dict[str, tuple[float, int]]:
        """χ² and dof of the noise-floor groups summed over this window and the latest
        earlier windows that do not overlap it or each other (the longest span of
        :data:`SPANS` there is history for, and the shorter ones); records this window."""
        chain, t_next = [], res.t_start_s
        for t0, t1, chis in reversed(self._chi_history):
            if len(chain) == SPANS[-1] - 1:
                break
            if t1 <= t_next + 1e-9:
                chain.append(chis)
                t_next = t0
        self._chi_history.append((res.t_start_s, res.t_end_s,
                                  {g: chi_g[g] for g in ACCUMULATED}))
        del self._chi_history[:-2 * SPANS[-1]]
        out: dict[str, tuple[float, int]] = {}
        for span in SPANS[1:]:
            if len(chain) < span - 1:
                break
            for g in ACCUMULATED:
                c = chi_g[g] + sum(ch[g] for ch in chain[:span - 1])
                key = f"{g}@{span}"
                out[key] = (c, span * dof_g[g])
        # the strongest span per group (the caller tests each at its own level)
        best: dict[str, tuple[float, int]] = {}
        for key, (c, d) in out.items():
            g = key.split("@")[0]
            p = special.gammaincc(0.5 * d, 0.5 * c)
            if g not in best or p < special.gammaincc(0.5 * best[g][1], 0.5 * best[g][0]):
                best[g] = (c, d)
        return best

    def _film(self, film: FilmCandidate) -> FilmCandidate:
        """The film candidate with its linearised whirl threshold and ratio (found once)."""
        if film.name not in self._films:
            self._films[film.name] = (film if np.isfinite(film.whirl_ratio)
                                      else with_threshold(self.model, film))
        return self._films[film.name]

    def _common_evidence(self, res: Residual, sig_g: dict[str, float],
                         significant: dict[str, bool]) -> dict[str, str]:
        j1 = res.order_index(1.0)
        ev = {"speed_rad_s": f"{res.speed_rad_s:.2f}",
              "residual_sigma": ", ".join(f"{g} {sig_g[g]:.1f}" + ("*" if significant[g]
                                                                  else "")
                                          for g in GROUPS)}
        for i, name in enumerate(self.plane_names):
            mf, mb = res.measured[j1, 2 * i], res.measured[j1, 2 * i + 1]
            hf, hb = res.healthy[j1, 2 * i], res.healthy[j1, 2 * i + 1]
            ev[f"1x_forward_{name}"] = f"{_cx(mf)} (healthy {_cx(hf)})"
            ev[f"1x_major_{name}"] = f"{_um(abs(mf) + abs(mb))} vs {_um(abs(hf) + abs(hb))}"
            k2 = res.order_index(2.0)
            ev[f"2x_{name}"] = _um(abs(res.measured[k2, 2 * i]) + abs(res.measured[k2, 2 * i + 1]))
        return ev

    def _line_verdict(self, res: Residual) -> dict[str, bool]:
        """Is the strongest sub-synchronous line forward, persistent (not decaying like a
        free vibration of the healthy model), locked in frequency across a speed change?"""
        cfg = self.config
        t_mid = 0.5 * (res.t_start_s + res.t_end_s)
        freq = abs(res.sub_order) * res.speed_rad_s
        sig_now = res.sub_chi2 > -2.0 * math.log(self.group_level)
        persistent = False
        prev = self._last_line
        if sig_now and prev is not None and prev[4]:
            t0, o0, a0, w0, _ = prev
            f0 = abs(o0) * w0
            same = abs(freq - f0) <= max(2.0 / res.n_revs * res.speed_rad_s,
                                         0.03 * freq) and np.sign(o0) == np.sign(res.sub_order)
            if same:
                wn, decay = self.reference.modes(res.speed_rad_s)
                rate = float(decay[np.argmin(np.abs(wn - freq))]) if wn.size else 0.0
                ratio = res.sub_amplitude_m / max(a0, 1e-300)
                persistent = ratio > math.exp(-cfg.transient_decay_fraction * rate
                                              * max(t_mid - t0, 0.0))
        locked = False
        if sig_now and persistent:
            for w_old, f_old in self._line_history:
                if (abs(res.speed_rad_s - w_old) >= cfg.lock_speed_change * w_old
                        and abs(freq - f_old) <= cfg.lock_frequency_tolerance * f_old):
                    locked = True
            self._line_history.append((res.speed_rad_s, freq))
            self._line_history = self._line_history[-64:]
        self._last_line = (t_mid, res.sub_order, res.sub_amplitude_m, res.speed_rad_s, sig_now)
        return {"forward": res.sub_order > 0, "persistent": persistent, "locked": locked}

    # ------------------------------------------------------------------ hysteresis
    def _hysteresis(self, kind: str, a: Assessment) -> FaultFlag | None:
        cfg = self.config
        st = self._state[kind]
        conf = a.scores[kind]
        ev = a.evidence[kind]
        where = a.locations.get(kind, "")
        active = st.flag is not None and st.flag.active
        if conf >= cfg.raise_confidence:
            if st.above == 0:
                st.streak_start = a.t_start_s
            st.above += 1
            st.below = 0
        elif conf < cfg.clear_confidence:
            st.below += 1
            st.above = 0
        else:
            st.above = 0
            st.below = 0
        if not active and st.above >= cfg.raise_windows:
            st.flag = FaultFlag(kind, where, WARN, conf, "", ev, st.streak_start, True)
            active = True
        if active:
            fl = st.flag
            if st.below >= cfg.clear_windows:
                fl.active = False
                fl.level = OK
                fl.confidence = conf
                fl.message = f"{kind} at {fl.plane}: cleared"
                return _snapshot(fl)
            if conf >= cfg.clear_confidence:
                fl.confidence = conf
                fl.evidence = ev
                if where:
                    fl.plane = where
            fl.level = ERROR if fl.confidence >= cfg.error_confidence else WARN
            fl.message = _MESSAGES[kind].format(plane=fl.plane, conf=fl.confidence)
            return _snapshot(fl)
        return None


def _free_forces(node: int, orders, res: Residual, sig: SpeedSignatures, y: np.ndarray,
                 sigma: np.ndarray, base: dict[int, float], misfit, kappa: float
                 ) -> tuple[float, list[str]]:
    """Change in cost when a free force (forward and backward circles) at ``node`` may
    explain each of ``orders`` — taken per order only where it pays for its four
    numbers; (cost change, the orders used)."""
    gain, used = 0.0, []
    for o in orders:
        k = res.order_index(o)
        B = np.stack([sig.force_f[o][:, node], sig.force_b[o][:, node]], axis=1) \
            / sigma[k][:, None]
        coef, *_ = np.linalg.lstsq(B, y[k], rcond=None)
        m = misfit(y[k], B @ coef) + 4 * kappa
        if m < base[k]:
            gain += m - base[k]
            used.append(f"{o:g}x")
    return gain, used


def _ordered_nonneg_fits(G: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per problem (leading axes), x = (a, b) maximising the explained ``2 r·x − xᵀGx``
    with a ≥ b ≥ 0 (a crack loses more stiffness across its front than along it);
    returns (x ``[..., 2]``, the explained value)."""
    g00, g01, g11 = G[..., 0, 0], G[..., 0, 1], G[..., 1, 1]
    r0, r1 = r[..., 0], r[..., 1]
    det = g00 * g11 - g01 * g01
    with np.errstate(divide="ignore", invalid="ignore"):
        a = np.where(det > 0, (g11 * r0 - g01 * r1) / det, -1.0)
        b = np.where(det > 0, (g00 * r1 - g01 * r0) / det, -1.0)
        ok = (a >= b) & (b >= 0)
        v_free = np.where(ok, a * r0 + b * r1, -np.inf)
        a0 = np.maximum(np.where(g00 > 0, r0 / g00, 0.0), 0.0)  # edge b = 0
        v0 = a0 * r0
        g = g00 + 2 * g01 + g11
        a1 = np.maximum(np.where(g > 0, (r0 + r1) / g, 0.0), 0.0)  # edge b = a
        v1 = a1 * (r0 + r1)
    x = np.stack([np.where(ok, a, 0.0), np.where(ok, b, 0.0)], axis=-1)
    v = np.where(ok, v_free, 0.0)
    for vv, xx in ((v0, np.stack([a0, np.zeros_like(a0)], -1)), (v1, np.stack([a1, a1], -1))):
        better = vv > v
        x = np.where(better[..., None], xx, x)
        v = np.where(better, vv, v)
    return x, np.maximum(v, 0.0)


def _cone_fit(ga: np.ndarray, gb: np.ndarray, y: np.ndarray, mu_max: float) -> np.ndarray:
    """Real (a, b) minimising |y − a ga − b gb|² with a ≥ 0 and 0 ≤ b ≤ μ_max a (a contact
    force that pushes back along the displacement, friction at right angles)."""
    G = np.stack([np.concatenate([ga.real, ga.imag]), np.concatenate([gb.real, gb.imag])],
                 axis=1)
    yy = np.concatenate([y.real, y.imag])
    sol, *_ = np.linalg.lstsq(G, yy, rcond=None)
    a, b = sol
    if a >= 0 and -0.05 * a <= b <= mu_max * a:
        return sol
    best, best_r = np.zeros(2), float(yy @ yy)
    for d in (np.array([1.0, 0.0]), np.array([1.0, mu_max])):
        g = G @ d
        t = max(float(g @ yy) / max(float(g @ g), 1e-300), 0.0)
        r = float(np.sum((yy - t * g) ** 2))
        if r < best_r:
            best, best_r = t * d, r
    return best


def _snapshot(fl: FaultFlag) -> FaultFlag:
    """A copy, so the flags returned by one update do not change with later ones."""
    return replace(fl, evidence=dict(fl.evidence))


_MESSAGES = {
    "rub": "rub suspected at {plane} (confidence {conf:.2f}): contact signature",
    "crack": "breathing crack suspected at {plane} (confidence {conf:.2f}): harmonics "
             "fit a crack there",
    "oil_whirl": "oil whirl at {plane} (confidence {conf:.2f}): persistent forward "
                 "sub-synchronous line",
    "oil_whip": "oil whip at {plane} (confidence {conf:.2f}): sub-synchronous line locked "
                "in frequency",
    "sync_change": "1x departs from the healthy model (confidence {conf:.2f}): like an "
                   "unbalance change at {plane}",
}
