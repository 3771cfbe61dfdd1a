"""Typed contracts of the model kinds (placeholder; the lead's version replaces this file)."""
