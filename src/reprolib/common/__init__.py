"""Helpers shared by more than one report (kept here so no report imports another's modules)."""
