"""The one home of the settling rules (ppp_pin.settling) against closed forms written here."""

import math

import numpy as np
import pytest

from ppp_pin import analysis, envelope, settling


def _uniform(T: float, steps: int) -> np.ndarray:
    return np.linspace(0.0, T, steps + 1)


@pytest.mark.parametrize("steps", [10, 19, 99, 1000, 1999, 2000, 2005, 2009, 2010, 3001])
def test_last_window_is_the_last_tenth_of_the_duration(steps):
    """With N + 1 samples t_i = i T / N the last 10 % of the duration is t_i >= 0.9 T, i.e.
    10 i >= 9 N in integers: N - ceil(9 N / 10) + 1 samples."""
    expected = steps - (-(-9 * steps // 10)) + 1
    window = settling.last_window(steps + 1)
    assert window.stop == steps + 1
    assert window.stop - window.start == expected


def test_steady_window_averages_the_last_tenth_and_at_least_a_tenth_of_a_second():
    """A 2 s run at dt = 1 ms: the window is t in [1.8, 2] (201 samples), so the mean of s = t
    over it is 1.9 exactly. The copy of experiments/interaction and arms (n // 10 rows) took
    200 samples and gave 1.9005: the test tells the two apart."""
    t = _uniform(2.0, 2000)
    window = settling.steady_window(len(t), 1e-3)
    assert t[window].mean() == pytest.approx(1.9, abs=1e-12)
    old = slice(len(t) - max(round(0.1 / 1e-3), len(t) // 10), None)
    assert t[old].mean() == pytest.approx(1.9005, abs=1e-12)
    # a 0.5 s run: 10 % would be 51 samples, the floor of 0.1 s is 100 steps of 1 ms
    assert settling.steady_window(501, 1e-3) == slice(401, 501)


def test_at_rest_on_a_decay_by_its_closed_form():
    """s = e^(-a t) on [0, 10]: over t >= 9 the speed a e^(-a t) is at most a e^(-9a) against a
    peak a, so it is at rest iff e^(-9a) <= 1 %, i.e. a >= ln(100) / 9; the position test
    e^(-9a) (1 - e^(-a)) <= 1 % (1 - e^(-10a)) is weaker."""
    t = _uniform(10.0, 10_000)
    critical = math.log(100.0) / 9.0
    for a, expected in ((1.02 * critical, True), (0.98 * critical, False)):
        s = np.exp(-a * t)
        assert settling.at_rest(s, -a * s) is expected
    a = 0.98 * critical  # not at rest by its speed, but its position alone is within 1 %
    assert math.exp(-9 * a) * (1 - math.exp(-a)) <= 0.01 * (1 - math.exp(-10 * a))
    assert settling.at_rest(np.exp(-a * t))


def test_at_rest_refuses_motion_constant_and_broken_signals():
    t = _uniform(10.0, 10_000)
    assert not settling.at_rest(np.sin(2 * np.pi * t))
    assert settling.at_rest(np.full((t.size, 3), 0.4), np.zeros((t.size, 3)))  # never moved
    assert not settling.at_rest(np.where(t < 5, 1.0, np.nan))
    assert not settling.at_rest(np.zeros(t.size), np.full(t.size, np.inf))
    assert not settling.at_rest(np.zeros((0, 3)))
    # one joint at rest and one still moving: not at rest
    q = np.column_stack([np.exp(-2 * t), 0.5 * np.sin(t)])
    assert not settling.at_rest(q)


def test_settling_time_of_an_exponential_by_its_closed_form():
    """e(t) = e^(-t) (1, 2) leaves the 2 % band for good at t = ln 50: the settling time is the
    first sample after it."""
    dt = 1e-3
    t = np.arange(0, 8001) * dt
    error = np.exp(-t)[:, None] * np.array([1.0, 2.0])
    expected = (math.floor(math.log(50.0) / dt) + 1) * dt
    assert settling.settling_time(t, error) == pytest.approx(expected, abs=1e-12)
    assert settling.settling_time(t, np.zeros((t.size, 2))) == 0.0
    assert settling.settling_time(t[:1000], error[:1000]) is None  # still outside at 1 s
    assert analysis.settling_time is settling.settling_time
    assert analysis.SETTLING_BAND == settling.BAND == 0.02


def test_envelope_settled_is_the_one_rule_on_q_and_dq():
    class Run:
        def __init__(self, q, dq):
            self.q, self.dq = q, dq

    t = _uniform(10.0, 10_000)
    a = 1.02 * math.log(100.0) / 9.0
    q = np.column_stack([np.exp(-a * t), np.full(t.size, 0.2)])
    dq = np.column_stack([-a * np.exp(-a * t), np.zeros(t.size)])
    assert envelope.settled(Run(q, dq))
    assert not envelope.settled(Run(q, dq + np.sin(t)[:, None]))


def test_tracking_tail_is_the_last_two_seconds():
    """t_i = i / 1000 on [0, 8]: the last 2 s are t >= 6, i.e. i >= 6000: 2001 samples."""
    t = np.arange(0, 8001) / 1000.0
    tail = settling.tracking_tail(t)
    assert tail.sum() == 2001 and tail[6000] and not tail[5999]
