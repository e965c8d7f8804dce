"""bench/sim."""
