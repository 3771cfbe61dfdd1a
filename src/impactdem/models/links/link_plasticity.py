"""Plastic links of the paper, eq. (2)-(3): spring + plastic link, von Mises in link-force space.

Yield function per link (docs/theory.md §2.3):

    phi(f_n, f_s) = ½ (lambda_n / k_n) f_n^2 + ½ (lambda_s / k_s) f_s^2 - V_l sigma_y^2 / (18 G)

with k the series link stiffnesses and V_l the link's volume share (mean element volume): the
element's distortional energy at yield, V sigma_y^2/(6G), shared by its three links. The
``printed`` variant takes k in eq. (2) as the eq. (1) half-link stiffness (twice the series value)
and so yields at sqrt(2) sigma_y in a uniform state. Associated flow du^p = dgamma dphi/df; the
closest-point return f_c = f_c^tr / (1 + dgamma lambda_c) is solved for dgamma by Newton.
Hardening: sigma_y = sigma_0 + H eps_l with eps_l = (link plastic work) / (V_l sigma_y / 3).
"""

from __future__ import annotations

from numba import njit


@njit(cache=True)
def return_map(fn, fs, kn, ks, lam_n, lam_s, cap):
    """Closest-point return onto phi = 0 from the trial forces; returns (fn, fs, dgamma).

    ``cap`` is the right-hand side V sigma_y^2 / (18 G) (already including the variant factor).
    """
    an = lam_n / kn
    as_ = lam_s / ks
    phi = 0.5 * an * fn * fn + 0.5 * as_ * fs * fs - cap
    if phi <= 0.0:
        return fn, fs, 0.0
    g = 0.0
    for _ in range(50):
        dn = 1.0 + g * lam_n
        ds = 1.0 + g * lam_s
        val = 0.5 * an * fn * fn / (dn * dn) + 0.5 * as_ * fs * fs / (ds * ds) - cap
        der = -an * fn * fn * lam_n / (dn * dn * dn) - as_ * fs * fs * lam_s / (ds * ds * ds)
        if der == 0.0:
            break
        step = val / der
        g -= step
        if g < 0.0:
            g = 0.0
        if abs(step) <= 1e-14 * (1.0 + g):
            break
    return fn / (1.0 + g * lam_n), fs / (1.0 + g * lam_s), g
