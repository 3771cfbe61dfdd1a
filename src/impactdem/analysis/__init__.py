"""Analyses shared by the tests, the validation scripts and the CLI (stability, waves, Taylor)."""
