"""Robustness: the margins against terrain, pushes and payloads (margins), found by
bisection (run), and the targets walked at several phases of the cycle (targets)."""
