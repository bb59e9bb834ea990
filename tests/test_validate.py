"""The shared input checks: every bad value gets a ValueError that names the argument."""

import numpy as np
import pytest

from scara_lab._validate import as_finite_array, as_scalar


@pytest.mark.parametrize("value", [1, 2.5, np.float32(0.25), np.int64(3), np.array(4.0)])
def test_as_scalar_returns_a_python_float(value):
    out = as_scalar("dt", value)
    assert type(out) is float and out == float(value)


@pytest.mark.parametrize("value, match", [
    ("x", "`dt` must be a number, got 'x'"),
    (None, "`dt` must be a number, got None"),
    (True, "`dt` must be a number, got True"),
    ([1.0, 2.0], r"`dt` must be one number, got an array of shape \(2,\)"),
    (float("nan"), "`dt` must be a finite number, got nan"),
    (float("inf"), "`dt` must be a finite number, got inf"),
    (object(), "`dt` must be a number"),
])
def test_as_scalar_names_the_argument(value, match):
    with pytest.raises(ValueError, match=match):
        as_scalar("dt", value)


def test_as_scalar_ranges_name_the_value_and_unit():
    with pytest.raises(ValueError, match="`dt` must be positive, got 0 s"):
        as_scalar("dt", 0, positive=True, unit="s")
    with pytest.raises(ValueError, match="`tol` must not be negative, got -1"):
        as_scalar("tol", -1, nonnegative=True)
    assert as_scalar("tol", 0, nonnegative=True) == 0.0


def test_zero_dimensional_non_finite_message_has_no_empty_index():
    # Regression: a NaN scalar was reported as "`x[()]` is nan".
    with pytest.raises(ValueError) as info:
        as_finite_array("x", float("nan"))
    assert "[()]" not in str(info.value) and "`x` must be a finite number" in str(info.value)
    with pytest.raises(ValueError, match=r"`q\[1\]` is nan"):
        as_finite_array("q", [0.0, float("nan")])


def test_none_is_named_as_none_not_as_nan():
    with pytest.raises(ValueError, match="`kp` must be an array of real numbers, got None"):
        as_finite_array("kp", None)


@pytest.mark.parametrize("value", [True, False, np.bool_(True)])
def test_as_bool_takes_bools(value):
    from scara_lab._validate import as_bool
    assert as_bool("on", value) is bool(value)


@pytest.mark.parametrize("value", [0, 1, "no", None, np.array([True])])
def test_as_bool_refuses_the_rest(value):
    from scara_lab._validate import as_bool
    with pytest.raises(ValueError, match="`on` must be True or False"):
        as_bool("on", value)
