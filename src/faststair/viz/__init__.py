"""Figures: `faststair plot ...`."""
