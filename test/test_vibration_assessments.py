"""
What the vibration monitor gives (vibration.assessments): instants of joints, and none.

An empty set of estimates must read as a real one does (the same fields, dtypes and shapes),
so that code written against a monitor's output never meets another type at the start.
"""

from crb_stability.vibration import VibrationAssessments, VibrationMonitor, VibrationSettings
import numpy as np

T0 = 1_800_000_000 * 10 ** 9


def real(joints=3, seconds=4.0):
    """Return a monitor's estimates of a sine on ``joints`` joints at 200 Hz."""
    t = np.arange(int(seconds * 200)) / 200.0
    x = 1e-3 * np.sin(2 * np.pi * 10.0 * t)[:, None] * np.ones(joints)
    monitor = VibrationMonitor(VibrationSettings(rate_hz=2.0, max_frequency=20.0,
                                                 min_frequency=2.0, window=5.0),
                               np.ones(joints))
    monitor.add(T0 + np.round(t * 1e9).astype(np.int64), x, np.zeros(t.size, dtype=bool))
    return monitor.take()


def test_no_estimates_read_as_estimates_do():
    made = real()
    assert len(made) >= 4
    empty = VibrationAssessments.empty(3)
    assert len(empty) == 0
    for field, got, want in zip(VibrationAssessments._fields, empty, made):
        assert got.dtype == want.dtype, field
        assert got.shape == (0,) + want.shape[1:], field


def test_instants_come_from_row_estimates_instant_major():
    made = real(joints=2)
    # Stamps given as floats are int64 [ns], ages given as ints float [s].
    rebuilt = VibrationAssessments.of([f.ravel() for f in made[:19]], made.age.ravel(),
                                      list(made.message.ravel()), made.stamp_ns.tolist(),
                                      made.now_ns.tolist())
    floats = VibrationAssessments.of([f.ravel() for f in made[:19]],
                                     np.zeros(made.age.size, dtype=int),
                                     list(made.message.ravel()), made.stamp_ns.astype(float),
                                     made.now_ns.astype(float))
    assert floats.stamp_ns.dtype == np.int64 and floats.now_ns.dtype == np.int64
    assert floats.age.dtype == float
    for field, got, want in zip(VibrationAssessments._fields, rebuilt, made):
        assert got.shape == want.shape and got.dtype == want.dtype, field
        assert np.array_equal(got, want, equal_nan=got.dtype.kind == 'f'), field
    assert rebuilt.stamp_ns.dtype == np.int64 and rebuilt.now_ns.dtype == np.int64
    assert rebuilt.age.dtype == float and rebuilt.message.dtype == object


def test_estimates_join_in_order_and_empty_parts_add_nothing():
    made = real()
    first, second = (VibrationAssessments(*(f[:2] for f in made)),
                     VibrationAssessments(*(f[2:] for f in made)))
    joined = VibrationAssessments.concat([VibrationAssessments.empty(3), first,
                                          VibrationAssessments.empty(3), second], 3)
    for field, got, want in zip(VibrationAssessments._fields, joined, made):
        assert np.array_equal(got, want, equal_nan=got.dtype.kind == 'f'), field
    nothing = VibrationAssessments.concat([VibrationAssessments.empty(3)], 3)
    assert len(nothing) == 0 and nothing.level.shape == (0, 3)
    assert len(VibrationAssessments.concat([], 4)) == 0
    assert VibrationAssessments.concat([], 4).frequency.shape == (0, 4)
