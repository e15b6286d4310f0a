"""The validators and the exact file-name tokens."""
import numpy as np
import pytest
from hypothesis import given, strategies as st

from roughjam import checks


@pytest.mark.parametrize("check, value, message", [
    (checks.integer(lo=2), 1, "n must be an integer >= 2 (got 1)"),
    (checks.integer(lo=2, even=True), 3, "n must be an even integer >= 2 (got 3)"),
    (checks.integer(lo=0, hi=5), 6, "n must be an integer in [0, 5] (got 6)"),
    (checks.integer(lo=0), True, "n must be an integer >= 0 (got True)"),
    (checks.integer(lo=0), 2.0, "n must be an integer >= 0 (got 2.0)"),
    (checks.number(lo=0.0, lo_open=True), 0.0, "n must be a finite number > 0 (got 0.0)"),
    (checks.number(lo=0.0, hi=1.0), float("nan"), "n must be a number in [0, 1] (got nan)"),
    (checks.number(lo=0.0, hi=1.0, hi_open=True), 1.0, "n must be a number in [0, 1) (got 1.0)"),
    (checks.number(), "1", "n must be a finite number (got '1')"),
    (checks.choice("a", "b"), "c", "n must be 'a' or 'b' (got 'c')")])
def test_every_check_names_the_parameter_and_what_is_allowed(check, value, message):
    with pytest.raises(ValueError) as e:
        check("n", value)
    assert str(e.value) == message


def test_checks_convert_numpy_scalars_to_python_numbers():
    assert type(checks.integer(lo=0)("n", np.int32(4))) is int
    assert type(checks.number()("x", np.float32(0.5))) is float
    assert checks.boolean("b", True) is True
    with pytest.raises(ValueError, match="^b must be true or false"):
        checks.boolean("b", 1)


@given(st.floats(allow_nan=False, allow_infinity=False))
def test_a_token_gives_back_its_value_exactly(x):
    t = checks.token(x)
    assert float(t) == x and "_" not in t


def test_tokens_stay_short_where_g_is_exact():
    assert [checks.token(x) for x in (0.1, 1.0, 1e-5, 10000.0)] == ["0.1", "1", "1e-05", "10000"]
    assert checks.token(0.1000001) == "0.1000001" and checks.token(1 / 3) == repr(1 / 3)
