"""Strain recovery ``mls`` (moving least squares). Placeholder until implemented."""

MODELS = ()
