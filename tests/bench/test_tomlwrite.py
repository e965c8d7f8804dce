"""The effective config written as TOML reads back to the same document."""

import math
import tomllib

from hypothesis import given
from hypothesis import strategies as st

from bench.tomlwrite import dumps

keys = st.text(min_size=1, max_size=8)
scalars = (st.booleans() | st.integers(-2**63, 2**63 - 1) | st.text(max_size=10)
           | st.floats(allow_nan=False))
values = st.recursive(scalars, lambda inner: st.lists(inner, max_size=3)
                      | st.dictionaries(keys, inner, max_size=3), max_leaves=8)
documents = st.dictionaries(keys, st.dictionaries(keys, values, max_size=4), max_size=4)


@given(documents)
def test_round_trip(document: dict) -> None:
    assert tomllib.loads(dumps(document)) == document


def test_non_finite_floats() -> None:
    back = tomllib.loads(dumps({"a": {"x": math.inf, "y": -math.inf, "z": math.nan}}))["a"]
    assert back["x"] == math.inf and back["y"] == -math.inf and math.isnan(back["z"])
