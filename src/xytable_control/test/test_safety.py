"""Motion safety (pure): following-error and soft-travel-limit trips, latched."""
import pytest

from xytable_control.safety import MotionSafety


def _safety():
    return MotionSafety((0.03, 0.03), (0.55, 0.55), (1.05, 1.05))


def test_no_trip_inside_the_limits():
    s = _safety()
    assert s.check(1, (0.8, 0.8), (0.81, 0.79)) == '' and s.tripped_at == -1


def test_following_error_trips_naming_the_axis_and_value_and_latches():
    s = _safety()
    assert s.check(5, (0.8, 0.8), (0.8, 0.8)) == ''
    reason = s.check(6, (0.8, 0.8), (0.8, 0.8312))
    assert reason.startswith('following error: y = 31.2 mm exceeds 30 mm') and s.tripped_at == 6
    assert s.check(7, (0.8, 0.8), (0.8, 0.8)) == reason       # latched


def test_soft_travel_limit_trips_even_without_a_reference():
    s = _safety()
    reason = s.check(3, (1.0601, 0.8), None)
    assert reason.startswith('travel limit: x = 1.0601 m outside the soft limits [0.55, 1.05] m')


def test_zero_disables_the_following_error_check():
    s = MotionSafety((0.0, 0.0), (0.0, 0.0), (2.0, 2.0))
    assert s.check(1, (0.8, 0.8), (1.5, 0.1)) == ''


def test_bad_limits_are_refused():
    with pytest.raises(ValueError, match='must be below'):
        MotionSafety((0.03, 0.03), (1.0, 0.5), (0.9, 1.0))
    with pytest.raises(ValueError, match='>= 0'):
        MotionSafety((-0.1, 0.03), (0.5, 0.5), (1.0, 1.0))


def test_a_return_from_outside_the_soft_limits_is_allowed_until_the_reentry_is_over():
    s = MotionSafety((0.03, 0.03), (0.55, 0.55), (1.05, 1.05))
    s.allow_return(120, (1.0546, 0.9))
    assert s.check(100, (1.0580, 0.9), (1.0580, 0.9)) == ''       # within the margin
    assert 'travel limit' in MotionSafety((0.03, 0.03), (0.55, 0.55), (1.05, 1.05)).check(
        100, (1.0580, 0.9))
    s2 = MotionSafety((0.03, 0.03), (0.55, 0.55), (1.05, 1.05))
    s2.allow_return(120, (1.0546, 0.9))
    assert 'travel limit' in s2.check(101, (1.0650, 0.9))          # further out: a trip
    s3 = MotionSafety((0.03, 0.03), (0.55, 0.55), (1.05, 1.05))
    s3.allow_return(120, (1.0546, 0.9))
    assert 'travel limit' in s3.check(120, (1.0546, 0.9))          # over: the limits again
