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


# --- the one-frequency default for commensurate rotor speeds, with (l1, l2) labels ------

def test_dual_rotor_default_is_the_collapsed_box_labelled_by_torus_indices():
    from rotor_twin.solvers.harmonic_balance.harmonics import for_model

    torus = box((3, 3), (1.0, 1.4))
    h = for_model([1.0, 1.4], 3)
    assert h.n_base == 1 and h.n_harmonics == 25 and h.is_collapsed and h.n_merged == 0
    assert h == collapse_to_one_frequency(torus) and h.origin == torus
    assert h.grid == (256,) and torus.grid == (64, 64)  # 1-D: cell-averaged arc windows
    # every term's label is the torus index of the same frequency, one-to-one
    assert {tuple(r) for r in h.multi_indices} == {tuple(r) for r in torus.indices}
    np.testing.assert_allclose(h.multi_indices @ np.array([1.0, 1.4]), h.frequency_ratios(),
                               atol=1e-12)
    assert np.array_equal(h.indices[:, 0], h.labels @ np.array([5, 7]))
    assert np.array_equal(h.multi_base_ratios, [1.0, 1.4])
    assert np.array_equal(h.multi_rotor_index, np.eye(2, dtype=int))
    # the rotors' 1× lines and combination names read as on the torus
    assert [tuple(h.multi_indices[i]) for i in h.rotor_lines()] == [(1, 0), (0, 1)]
    assert [h.indices[i, 0] for i in h.rotor_lines()] == [5, 7]
    names = h.term_names()
    assert names[h.label_position([-1, 1])] == "ω2−ω1"
    assert names[h.label_position([2, -1])] == "2ω1−ω2"
    assert names[0] == "0" and names[h.label_position([1, 1])] == "ω1+ω2"
    # a plain set is its own multi-frequency view
    assert torus.multi_indices is torus.indices and not torus.is_collapsed
    assert torus.term_names()[torus.position([-1, 1])] == "ω2−ω1"


def test_torus_on_request_and_for_incommensurate_speeds():
    from rotor_twin.solvers.harmonic_balance.harmonics import for_model

    assert for_model([1.0, 1.4], 3, torus=True) == box((3, 3), (1.0, 1.4))
    assert for_model([1.0, 1.4], 3, oversampling=32, torus=True).grid == (128, 128)
    irr = for_model([1.0, np.sqrt(2.0)], 3)
    assert irr.n_base == 2 and not irr.is_collapsed and irr.n_harmonics == 25
    # one speed ratio: the one-frequency set as before, its own labels
    one = for_model([1.0], 3, torus=True)
    assert one.n_base == 1 and not one.is_collapsed and one.term_names() == ["0", "Ω", "2Ω",
                                                                            "3Ω"]
    assert single_frequency(4, 2).term_names()[1:4] == ["Ω/2", "Ω", "3Ω/2"]


def test_coinciding_frequencies_keep_the_lowest_order_label():
    h5 = box((5, 5), (1.0, 1.4))
    c = collapse_to_one_frequency(h5)
    assert c.n_harmonics == 49 and c.n_merged == 12 and "12 coinciding terms merged" in c.label
    n_all = h5.indices @ np.array([5, 7])
    for h in range(c.n_harmonics):
        same = h5.indices[n_all == c.indices[h, 0]]  # all torus terms at this frequency
        order = np.abs(same).sum(axis=1)
        assert int(np.abs(c.labels[h]).sum()) == order.min()
    # e.g. n = 20: (4, 0) is kept, not (−3, 5)
    assert tuple(c.labels[c.position([20])]) == (4, 0)
    assert tuple(c.labels[c.position([1])]) == (3, -2)


def test_labels_are_checked_and_part_of_the_key():
    HS = type(box((1, 1), (1.0, 1.4)))
    c = collapse_to_one_frequency(box((3, 3), (1.0, 1.4)))
    plain = HS(c.base_ratios, c.indices, c.rotor_index, c.grid)
    assert plain != c and hash(plain) != hash(c)
    assert c == collapse_to_one_frequency(box((3, 3), (1.0, 1.4)))
    with pytest.raises(ValueError, match="together"):
        HS(c.base_ratios, c.indices, c.rotor_index, c.grid, labels=c.labels)
    wrong = c.labels.copy()
    wrong[[5, 7]] = wrong[[7, 5]]  # ω1 and ω2 swapped: frequencies no longer match
    with pytest.raises(ValueError, match="same frequencies"):
        HS(c.base_ratios, c.indices, c.rotor_index, c.grid, labels=wrong, origin=c.origin)
    with pytest.raises(KeyError):
        c.label_position([4, 0])
    # collapsing again changes nothing and keeps the torus labels
    assert collapse_to_one_frequency(c) == c
