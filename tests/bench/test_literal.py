"""`--set` values are TOML literals, else bare strings."""

import pytest

from bench.literal import parse_literal


@pytest.mark.parametrize(("text", "value"), [
    ("3", 3), ("-3", -3), ("0.5", 0.5), ("1e-3", 1e-3), ("true", True), ('"a b"', "a b"),
    ("[1, 2]", [1, 2]), ("{ a = 1 }", {"a": 1}), ("single-drive", "single-drive"),
    ("ws://127.0.0.1:1/", "ws://127.0.0.1:1/"), ("", ""),
])
def test_parse_literal(text: str, value: object) -> None:
    assert parse_literal(text) == value
