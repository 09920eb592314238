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
