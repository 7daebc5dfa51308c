"""Evaluation as in the paper: success ratio, velocity MAE, foothold error, figures, report."""
