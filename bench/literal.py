"""Command-line values as TOML literals, so `--set` and bus options read like a config file."""

import tomllib


def parse_literal(text: str) -> object:
    """Parse `text` as a TOML value (int, float, bool, string, array, inline table).

    A text that is no TOML literal is returned as the bare string, so `--set bench.name=vsa`
    needs no quotes.
    """
    if "\n" in text or "\r" in text:
        raise ValueError(f"{text!r} spans several lines; give one value")
    try:
        return tomllib.loads(f"value = {text}")["value"]
    except tomllib.TOMLDecodeError:
        return text
