"""Harmonic index sets: the paper's counts, half-plane rule, collapse to one base."""

import numpy as np
import pytest
from rotor_twin.solvers.harmonic_balance.harmonics import (
    aft_samples,
    box,
    collapse_to_one_frequency,
    commensurate_base,
    single_frequency,
)


def test_paper_term_counts():
    h3 = box((3, 3), (1.0, 1.4))
    assert h3.n_harmonics == 25  # the paper's 25 terms (DC + 24)
    # R = 5: 61 lattice terms, of which 49 distinct frequencies (the paper's r = 49)
    h5 = box((5, 5), (1.0, 1.4))
    assert h5.n_harmonics == 61
    assert collapse_to_one_frequency(h5).n_harmonics == 49


def test_half_plane_and_no_duplicates():
    h = box((3, 3), (1.0, 1.4))
    nu = h.frequency_ratios()
    assert nu[0] == 0 and np.all(nu[1:] > 0)
    rows = {tuple(r) for r in h.indices}
    assert not any(tuple(-np.array(r)) in rows for r in rows if any(r))
    # a tie on l·ω = 0 is broken by the first non-zero index
    h0 = box((1, 1), (1.0, 1.0))
    assert (1, -1) in {tuple(r) for r in h0.indices}
    assert (-1, 1) not in {tuple(r) for r in h0.indices}


def test_sum_limit_diamond():
    h = box((3, 3), (1.0, 1.4), sum_limit=3)
    assert np.all(np.abs(h.indices).sum(axis=1) <= 3)
    assert h.n_harmonics == 13


def test_subharmonic_base_and_grid():
    h = single_frequency(6, subharmonic=2)
    assert h.rotor_index[0, 0] == 2
    assert np.allclose(h.frequencies(100.0), 50.0 * np.arange(7))
    assert aft_samples(7) == 64 and aft_samples(1) == 16
    with pytest.raises(ValueError):
        type(h)(h.base_ratios, h.indices, h.rotor_index, (8,))


def test_commensurate_base():
    b, m = commensurate_base([1.0, 1.4])
    assert b == pytest.approx(0.2) and list(m) == [5, 7]
    c = collapse_to_one_frequency(box((3, 3), (1.0, 1.4)))
    assert list(c.rotor_index.ravel()) == [5, 7]
    assert c.indices.max() == 36
