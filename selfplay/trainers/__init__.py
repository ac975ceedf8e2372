"""Trainers behind `selfplay train NAME` (listed in `TRAINERS`, selfplay/registry.py)."""
