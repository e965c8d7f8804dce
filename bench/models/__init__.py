"""bench/models."""
