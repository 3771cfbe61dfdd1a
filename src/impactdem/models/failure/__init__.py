"""Failure criteria (kind ``failure``): they turn the continuum into a discontinuum."""
