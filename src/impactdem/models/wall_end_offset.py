"""Rigid-wall penalty with the end offset carried by the deformation (docs/theory.md §8).

An element touches the wall with its end face, a distance c (its ``surface_offset``: R for a full
cell, 0 for an end half cell) from its centre in the reference configuration. The plain penalty
keeps that distance rigid, so a full cell of the wall row can never come closer to the wall than
R, however much the material under its centre is compressed. At a Taylor impact face the axial
stretch F_zz falls to ~0.6 and that rigid spacer holds the full cells of the wall row up: the wall
layer is under-expanded radially (the hoop stretch along the whole wall 3 % below the FE's at
K = 16) and R_max comes out low by about one element radius (docs/validation.md §12).

Here the end face is the material point X_i - c n, carried to x_i - c F_i n (n the wall normal,
F_i the recovered deformation gradient of element i). The penetration and the energy are

    pen_i = s (p - x_i,a) + c_i F_i,aa,     E = ½ k_i max(0, pen_i)^2,

(s the normal sign, p the wall position, a the wall axis) and the forces are its exact gradient:
f_i,a += s k pen along the normal, plus the part through F_i, dE/dF_i,aa = k pen c, scattered
through the strain-recovery operator like the element stresses (theory.md §4.2). So the wall stays
conservative and its potential is booked in ``boundary_potential`` as before. Elements without a
strain fit have zero operator rows: F = I there and the offset is the reference one.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .wall_candidates import no_history, touching


@njit(inline="always")
def _deformed_penalty(i, x, f, F, offset, stiffness, axis, pos, sign):
    """The penalty of element i with the end offset c F_aa: adds the normal force to f[i] and
    returns (normal force [N], dE/dF_aa [N m], 0 where F does not enter, energy [J])."""
    c = offset[i]
    faa = F[i, axis, axis] if c > 0.0 else 1.0
    pen = sign * (pos - x[i, axis]) + c * max(faa, 0.0)
    if pen <= 0.0:
        return 0.0, 0.0, 0.0
    fi = stiffness[i] * pen
    f[i, axis] += sign * fi
    t = fi * c if c > 0.0 and faa > 0.0 else 0.0
    return fi, t, 0.5 * stiffness[i] * pen * pen


@njit
def _deformed_pass(elements, x, f, F, offset, stiffness, ptr, idx, grad, sign_k, params):
    axis = int(params[0])
    e = 0.0
    total = 0.0
    for i in elements:
        fi, t, ei = _deformed_penalty(i, x, f, F, offset, stiffness, axis, params[1], params[2])
        total += fi
        e += ei
        if t != 0.0:  # dE/dF_aa through the strain operator (a ring mirror flips axis 0)
            s = 0.0
            for k in range(ptr[i], ptr[i + 1]):
                j = idx[k]
                g = t * grad[k, axis]
                if axis == 0:
                    f[j, 0] -= sign_k[k] * g
                else:
                    f[j, axis] -= g
                s += g
            f[i, axis] += s
    params[3] = total
    return e


@njit(cache=True)
def wall_forces_deformed(x, f, F, offset, stiffness, ptr, idx, grad, sign_k, params):
    """Frictionless penalty wall, end offset c F_aa (see the module docstring).

    params: axis, position [m], normal sign, total normal force [N] (out). Returns the penalty
    energy [J]."""
    return _deformed_pass(range(x.shape[0]), x, f, F, offset, stiffness, ptr, idx, grad, sign_k,
                          params)


# Not cached on its own: compiled into the parallel step module (engine/codegen.py).
@njit
def wall_forces_deformed_parallel(x, f, F, offset, stiffness, ptr, idx, grad, sign_k, params):
    """:func:`wall_forces_deformed` over the elements near the wall, found on the threads
    (models/wall_candidates.py): bit-identical."""
    near = touching(x, offset, F, no_history(), int(params[0]), params[1], params[2])
    return _deformed_pass(near, x, f, F, offset, stiffness, ptr, idx, grad, sign_k, params)


def omega2_bound(offset, stiffness, mass, ptr, idx, grad, axis: int) -> float:
    """Largest k |d pen/d u|_M^2 over the elements [1/s^2]: for the rank-one stiffness k a a^T of
    one contact, the largest eigenvalue of M^-1 k a a^T is k sum_j a_j^2 / m_j, with
    a_i = 1 + c |sum_k g_k,a| (bounded) and a_j = c |g_k,a|."""
    n = offset.size
    owner = np.repeat(np.arange(n), np.diff(ptr))
    g = grad[:, axis]
    gsum = np.bincount(owner, weights=g, minlength=n)
    others = np.bincount(owner, weights=g * g / mass[idx], minlength=n)
    w2 = stiffness * ((1.0 + offset * np.abs(gsum)) ** 2 / mass + offset**2 * others)
    return float(w2.max()) if n else 0.0


@njit
def _deformed_pass3(elements, x, f, F, offset, stiffness, ptr, idx, grad, sign3, params):
    axis = int(params[0])
    e = 0.0
    total = 0.0
    for i in elements:
        fi, t, ei = _deformed_penalty(i, x, f, F, offset, stiffness, axis, params[1], params[2])
        total += fi
        e += ei
        if t != 0.0:
            s = 0.0
            for k in range(ptr[i], ptr[i + 1]):
                g = t * grad[k, axis]
                f[idx[k], axis] -= sign3[k, axis] * g
                s += g
            f[i, axis] += s
    params[3] = total
    return e


@njit(cache=True)
def wall_forces_deformed3(x, f, F, offset, stiffness, ptr, idx, grad, sign3, params):
    """The 3D form of :func:`wall_forces_deformed`: the strain operator of least-squares-3d
    carries a reflection per entry and component (``sign3`` (nnz, 3): -1 on the components a
    mirror ghost of a symmetry plane flips, else 1), so F_aa = 1 + sum_k (s_k,a u_j,a - u_i,a)
    g_k,a and the force on the neighbour j of a ghost entry is -s_k,a dE/dF_aa g_k,a.

    params: axis, position [m], normal sign, total normal force [N] (out). Returns the penalty
    energy [J]."""
    return _deformed_pass3(range(x.shape[0]), x, f, F, offset, stiffness, ptr, idx, grad, sign3,
                           params)


# Not cached on its own: compiled into the parallel step module (engine/codegen.py).
@njit
def wall_forces_deformed3_parallel(x, f, F, offset, stiffness, ptr, idx, grad, sign3, params):
    """:func:`wall_forces_deformed3` over the elements near the wall, found on the threads
    (models/wall_candidates.py): bit-identical."""
    near = touching(x, offset, F, no_history(), int(params[0]), params[1], params[2])
    return _deformed_pass3(near, x, f, F, offset, stiffness, ptr, idx, grad, sign3, params)


def omega2_bound3(offset, stiffness, mass, ptr, idx, grad, sign3, axis: int) -> float:
    """:func:`omega2_bound` for the 3D operator: a_j sums the entries of row i that act on the
    same element j (a real neighbour and its mirror ghosts, with their reflections)."""
    n = offset.size
    owner = np.repeat(np.arange(n), np.diff(ptr))
    g = grad[:, axis]
    gsum = np.bincount(owner, weights=g, minlength=n)
    pair, inverse = np.unique(owner * n + idx, return_inverse=True)
    a = np.bincount(inverse, weights=sign3[:, axis] * g, minlength=pair.size)
    j, i = pair % n, pair // n
    others = np.bincount(i, weights=a * a / mass[j], minlength=n)
    w2 = stiffness * ((1.0 + offset * np.abs(gsum)) ** 2 / mass + offset**2 * others)
    return float(w2.max()) if n else 0.0
