"""Host-side input checks: decisions and states (errors name the field and the range)."""

import urwpg_jax  # noqa: F401

import jax.numpy as jnp
import numpy as np
import pytest

from urwpg_jax.state import FishState
from urwpg_jax.validate import InvalidInputError, check_decisions, check_finite


def test_check_decisions__integers_pass_and_out_of_range_is_kept_for_clamping():
    """Integers outside 0..15 are the original's to clamp; they pass through unchanged as int32."""
    out = check_decisions([[20, -3], [7, 7]], fish_per_team=2)
    assert out.dtype == np.int32 and out.tolist() == [[20, -3], [7, 7]]


def test_check_decisions__integral_floats_are_converted():
    """A float that holds a whole number (e.g. 12.0) is accepted as that gear."""
    assert check_decisions(np.array([[12.0, 8.0]]), 1).tolist() == [[12, 8]]


@pytest.mark.parametrize(("bad", "match"), [
    ([[np.nan, 7]], "VCode is nan"),
    ([[3, np.inf]], "TCode is inf"),
    ([[3.5, 7]], "not an integer"),
    ([[3, 7, 1]], "shape"),
    ([["a", "b"]], "integers"),
])
def test_check_decisions__garbage_is_refused_with_the_field_named(bad, match):
    """NaN, infinity, fractions, wrong shapes and strings each give a clear error."""
    with pytest.raises(InvalidInputError, match=match):
        check_decisions(np.array(bad, dtype=object if isinstance(bad[0][0], str) else None), 1)


def test_check_decisions__wrong_count_names_fish_cnt_per_team():
    """Returning 2 decisions for a 3-fish team names FishCntPerTeam."""
    with pytest.raises(InvalidInputError, match="FishCntPerTeam"):
        check_decisions([[1, 7], [1, 7]], fish_per_team=3)


def test_check_finite__names_the_leaf():
    """A NaN in a state leaf is reported with the leaf's path."""
    fs = FishState.at_rest(jnp.array([[0.0, 1.0], [jnp.nan, 0.0]]), jnp.zeros((2,)))
    with pytest.raises(InvalidInputError, match=r"\.pos\[1, 0\]"):
        check_finite(fs, "fish")
    check_finite(FishState.at_rest(jnp.zeros((2, 2)), jnp.zeros((2,))))
