"""Analyses shared by the experiments (linear-systems facts, error metrics)."""
