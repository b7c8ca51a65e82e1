"""Dual rotor run-up (Fig. 4(b) in kind): every reported point is converged, and
the leading spectral lines at node 4 match Newmark CMS-20 at two speeds."""

import numpy as np
import pytest
from rotor_twin.solvers.harmonic_balance.api import run_up


def _lines(r, col, freqs, T, n_periods=4):
    sel = r.t > r.t[-1] - n_periods * T + 1e-12
    tw, x = r.t[sel], r.outputs[sel, col]
    return np.array([(2 if f > 0 else 1) * np.mean(x * np.exp(-1j * f * tw)) for f in freqs])


def test_run_up_converges_and_matches_newmark_cms20(dual_rotor):
    from rotor_twin.solvers.time_response import simulate

    speeds = np.linspace(100.0, 120.0, 5)
    br = run_up(dual_rotor, speeds, ["partial_rub"], node=4)
    assert not br.failures
    assert len(br.points) == len(speeds)
    for p in br.points:
        assert p.converged and p.residual < 1e-7
    i4 = dual_rotor.node_index(4)
    dof = dual_rotor.dof_index(4, "x")
    for p in (br.points[0], br.points[-1]):
        sol = p.solution
        assert np.abs(sol.F_nl).max() > 1.0  # in contact: a nonlinear state
        T = 2 * np.pi * 5 / p.speed  # common period of ω1 and 1.4 ω1
        r = simulate(br.extra_model, p.speed, 20 * T, faults=["partial_rub"], nodes=["4"],
                     n_modes=20, steps_per_rev=200)
        L = _lines(r, 0, sol.frequencies, T)
        X = sol.harmonics([dof])[:, 0]
        for k in np.argsort(-np.abs(L))[:2]:
            assert abs(X[k]) == pytest.approx(abs(L[k]), rel=2e-2)
        assert p.amplitude == pytest.approx(sol.max_radius(i4))


def test_waterfall_reads_rotor_lines_by_label_in_both_sets(dual_rotor):
    """The 3-D spectrum colours each rotor's 1× line and names the strongest
    combination terms from the (l1, l2) labels, whether the run-up ran on the
    default one-frequency set or on the torus. (Which combination terms are the
    strongest differs: the torus grid's aliasing inflates 3ω2−2ω1 = 220 rad/s,
    next to the 218 rad/s mode, about 4x.)"""
    import matplotlib.pyplot as plt
    from rotor_twin.plots.frequency import plot_waterfall

    speeds = np.array([100.0, 101.0])
    content = []
    for torus in (False, True):
        br = run_up(dual_rotor, speeds, ["partial_rub"], node=4, torus=torus)
        assert br.points[0].solution.hset.is_collapsed is not torus
        fig = plot_waterfall(br, br.extra_model.node_index(4), n_named=3,
                             rotor_names=["inner (ω1)", "outer (ω2)"])
        ax = fig.axes[0]
        legend = [t.get_text() for t in ax.get_legend().get_texts()]
        names = [t.get_text() for t in ax.texts if not t.get_text().startswith("1×")]
        plt.close(fig)
        assert "1× inner (ω1)" in legend and "1× outer (ω2)" in legend
        terms = set(br.points[0].solution.hset.term_names()) - {"0", "ω1", "ω2"}
        assert len(set(names)) == 3 and set(names) <= terms
        content.append(legend)
    assert content[0] == content[1]
