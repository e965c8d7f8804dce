"""bench.benches."""
