"""Helpers shared by the recording tests: deterministic rows and a real-time writer script."""
