"""Conformance kit: hypothesis strategies and checks that built-in and third-party models run.

``impactdem.testing.strain``: strain recoveries (:func:`run_strain_recovery_conformance`).
"""
