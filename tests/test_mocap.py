"""The motion-capture model's marker-loss chain: vectorised, and exactly the frame-by-frame chain."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from beetle_sim.envs.mocap import MocapParams, MotionCapture, marker_loss_chain


def _loop(start, lose, stay, valid):
    """The chain as written in words: one frame after the other."""
    state, out = start.copy(), np.zeros(lose.shape, dtype=bool)
    for i in range(lose.shape[1]):
        new = np.where(state, stay[:, i], lose[:, i])
        state = np.where(valid[:, i], new, state)
        out[:, i] = new & valid[:, i]
    return out


@settings(max_examples=300, deadline=None)
@given(
    m=st.integers(1, 6),
    n=st.integers(1, 80),
    p_lose=st.floats(0.0, 1.0),
    p_recover=st.floats(0.0, 1.0),
    seed=st.integers(0, 2**32 - 1),
)
def test_the_vectorised_chain_is_the_frame_by_frame_chain(m, n, p_lose, p_recover, seed):
    rng = np.random.default_rng(seed)
    draws = rng.random((m, n))
    valid = np.arange(n)[None, :] < rng.integers(1, n + 1, m)[:, None]
    start = rng.random(m) < 0.5
    lose, stay = draws < p_lose, draws >= p_recover
    np.testing.assert_array_equal(marker_loss_chain(start, lose, stay, valid), _loop(start, lose, stay, valid))


def test_long_run_loss_matches_each_trials_drawn_fraction():
    """Over a long trial the share of lost frames is the fraction that trial drew."""
    capture = MotionCapture(MocapParams(), num=4)
    n = 200_000
    for k in range(4):
        capture.start(k, np.random.default_rng(k))
    capture.observe(np.arange(4), np.zeros((4, n, 3)), np.full(4, n))
    np.testing.assert_allclose(capture.lost_frame_fraction(), capture.loss_fraction, atol=0.03)
    assert np.ptp(capture.loss_fraction) > 0.05  # the rows drew different fractions


def _tracked(params: MocapParams, n: int = 20_000, chunks: int = 7, seed: int = 3):
    """One trial at a constant true pose (heading 0.3 rad), observed in uneven chunks: the online
    and the analysed poses of every frame, and the capture."""
    capture = MotionCapture(params, num=1)
    capture.start(0, np.random.default_rng(seed))
    online, analysed = [], []
    for size in np.diff(np.linspace(0, n, chunks + 1).astype(int)):
        true = np.zeros((1, size, 3))
        true[..., 2] = 0.3
        online.append(capture.observe(np.array([0]), true, np.array([size]))[0])
        analysed.append(capture.analysed[0])
    return np.concatenate(online), np.concatenate(analysed), capture


def test_mislabelled_markers_give_the_controller_wrong_headings_and_the_analysis_drops_them():
    """With every mis-tracking episode mislabelled, the online heading is off by ±120° on about
    the trial's drawn share of frames (in whole episodes, either way), the analysed heading never
    is, and the mislabelled frames count as mis-tracked."""
    params = MocapParams(mislabel_fraction=1.0, filter_window_s=0.0, heading_noise_deg=0.0, loss_alpha=2, loss_beta=8)
    online, analysed, capture = _tracked(params)
    error = np.degrees(np.angle(np.exp(1j * (online[:, 2] - 0.3))))
    wrong = np.abs(error) > 1.0
    np.testing.assert_allclose(np.abs(error[wrong]), 120.0, atol=1e-6)
    assert (error[wrong] > 0).any() and (error[wrong] < 0).any()
    assert wrong.mean() == capture.lost_frame_fraction()[0] > 0.05
    np.testing.assert_allclose(analysed[:, 2], 0.3, atol=1e-9)
    # An episode keeps its sign: the error changes sign only across a tracked frame.
    flips = np.flatnonzero(np.diff(np.sign(error)) != 0)
    assert all(not (wrong[i] and wrong[i + 1]) or np.sign(error[i]) == np.sign(error[i + 1]) for i in flips)


def test_without_mislabels_the_analysis_sees_what_the_controller_sees():
    """The default capture loses markers only: analysed and online poses are the same. With half
    the episodes mislabelled, some mis-tracked frames carry a wrong heading online and some hold
    the last pose, and the analysis still sees the true heading."""
    params = MocapParams(loss_alpha=2, loss_beta=8, heading_noise_deg=0.0, filter_window_s=0.0)
    online, analysed, _ = _tracked(params)
    np.testing.assert_array_equal(online, analysed)
    np.testing.assert_allclose(online[:, 2], 0.3, atol=1e-9)
    mixed = MocapParams(loss_alpha=2, loss_beta=8, heading_noise_deg=0.0, filter_window_s=0.0, mislabel_fraction=0.5)
    online, analysed, capture = _tracked(mixed)
    wrong = np.abs(np.angle(np.exp(1j * (online[:, 2] - 0.3)))) > 1.0
    assert 0.1 < wrong.mean() / capture.lost_frame_fraction()[0] < 0.9
    np.testing.assert_allclose(analysed[:, 2], 0.3, atol=1e-9)


def test_capture_parameters_are_checked_by_name_and_range():
    import pytest

    with pytest.raises(ValueError, match=r"MocapParams.mislabel_fraction.*1.5"):
        MocapParams(mislabel_fraction=1.5)
    with pytest.raises(ValueError, match=r"MocapParams.mislabel_offset_deg"):
        MocapParams(mislabel_offset_deg=-1.0)
