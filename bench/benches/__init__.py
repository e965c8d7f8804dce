"""The benches by name: each one's shipped config (configs/NAME.toml), its [plant] model, and
how its simulated devices and plant are wired from a run's config (single-drive, vsa-hd,
cable-robot)."""
