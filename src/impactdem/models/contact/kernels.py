"""Penalty contact with Coulomb friction between element pairs (docs/theory.md §10)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange


@njit(cache=True, inline="always")
def normal_force(kn, delta, rng, vn, meff, zeta, dt, hertz):
    """Normal force of a contact pair (2D and 3D kernels): (f_n >= 0 [N], the tangent stiffness
    [N/m] (Hertz: 1.5 k_n s), the elastic energy [J], the damping dissipation over the step
    [J]). Hertz has the linear stiffness at delta = 1 % of the range ``rng`` [m]."""
    if hertz:
        s = math.sqrt(delta / (0.01 * rng))
        fel = kn * delta * s
        e = 0.4 * fel * delta
        kn = 1.5 * kn * s
    else:
        fel = kn * delta
        e = 0.5 * fel * delta
    # dashpot on the relative normal speed at the force time (t_n+1), predicted from the
    # half-step speed with the elastic force: the leapfrog v is half a step old
    c = 2.0 * zeta * math.sqrt(kn * meff)
    fn = fel - c * (vn + 0.5 * dt * fel / meff) / (1.0 + 0.5 * dt * c / meff)
    if fn < 0.0:
        fn = 0.0
    # the force acts over half of this step and half of the next: its work is taken with
    # the relative normal speed at the force time, v_n + (dt/2) f_n / m_eff (second order)
    return fn, kn, e, -(fn - fel) * (vn + 0.5 * dt * fn / meff) * dt


@njit(cache=True)  # once per chunk: compiled once, shared by both kernels
def _book(part, energy):
    """Add the chunks' (potential, friction, damping) in chunk order (the same sums at any
    thread count): friction dissipation to energy[7], damping to energy[5]; returns the
    contact potential [J]."""
    e = 0.0
    fric = 0.0
    damp = 0.0
    for c in range(part.shape[0]):
        e += part[c, 0]
        fric += part[c, 1]
        damp += part[c, 2]
    energy[5] += damp
    energy[7] += fric
    return e


@njit(cache=True)  # once per chunk: compiled once, shared by both kernels
def _pairs2(lo, hi, x, v, f, mass, pairs, pair_range, hist, kappa, params, dt):
    """The 2D law over the pairs lo:hi in order: (contact potential [J], friction dissipation
    [J], damping dissipation [J]) of those pairs."""
    axisym = params[0] > 0.0
    zeta = params[2]
    mu = params[3]
    kt_ratio = params[4]
    thick = params[5]
    hertz = params[6] > 0.0
    e = 0.0
    fric = 0.0
    damp = 0.0
    for p in range(np.uint64(lo), np.uint64(hi)):  # unsigned: no wraparound test per access
        i = np.uint64(pairs[p, 0])
        j = np.uint64(pairs[p, 1])
        dx = x[j, 0] - x[i, 0]
        dy = x[j, 1] - x[i, 1]
        d = math.sqrt(dx * dx + dy * dy)
        rng = pair_range[p]
        if d >= rng:
            if mu > 0.0 and (hist[p, 0] != 0.0 or hist[p, 1] != 0.0):
                # the pair lets go: its tangential spring unloads by slip as f_n -> 0, so the
                # energy it holds is dissipated by friction (else it would vanish unbooked)
                w = math.pi * (x[i, 0] + x[j, 0]) if axisym else thick
                kt = kt_ratio * kappa[i] * kappa[j] / (kappa[i] + kappa[j]) * w
                fric += 0.5 * kt * (hist[p, 0] * hist[p, 0] + hist[p, 1] * hist[p, 1])
            hist[p, 0] = 0.0
            hist[p, 1] = 0.0
            continue
        nx = dx / d
        ny = dy / d
        delta = rng - d
        w = math.pi * (x[i, 0] + x[j, 0]) if axisym else thick
        kn = kappa[i] * kappa[j] / (kappa[i] + kappa[j]) * w
        meff = mass[i] * mass[j] / (mass[i] + mass[j])
        dvx = v[j, 0] - v[i, 0]
        dvy = v[j, 1] - v[i, 1]
        vn = dvx * nx + dvy * ny
        fn, kn, de, dd = normal_force(kn, delta, rng, vn, meff, zeta, dt, hertz)
        e += de
        damp += dd
        # tangential spring, rotated into the current tangent plane, then incremented
        tx = hist[p, 0]
        ty = hist[p, 1]
        mag = math.sqrt(tx * tx + ty * ty)
        proj = tx * nx + ty * ny
        tx -= proj * nx
        ty -= proj * ny
        m2 = math.sqrt(tx * tx + ty * ty)
        if m2 > 0.0:
            tx *= mag / m2
            ty *= mag / m2
        ox = tx  # the old spring, rotated
        oy = ty
        dux = (dvx - vn * nx) * dt
        duy = (dvy - vn * ny) * dt
        tx += dux
        ty += duy
        ft_x = 0.0
        ft_y = 0.0
        if mu > 0.0:
            kt = kt_ratio * kn
            ft_x = kt * tx
            ft_y = kt * ty
            ft = math.sqrt(ft_x * ft_x + ft_y * ft_y)
            cap = mu * fn
            if ft > cap:
                scale = cap / ft
                ft_x *= scale
                ft_y *= scale
                tx *= scale
                ty *= scale
                # dissipated over the step, as the step integrates it (docs/theory.md §10.1):
                # the spring energy lost plus the trapezoidal work of the spring force on the
                # relative motion; cap x slip for steady sliding, and all of the drop
                # 1/2 kt (|xi_old|^2 - |xi|^2) when f_n falls at rest
                fric += 0.5 * kt * ((ox * ox + oy * oy) - (tx * tx + ty * ty)
                                    + (ox + tx) * dux + (oy + ty) * duy)
            et = 0.5 * kt * (tx * tx + ty * ty)
            e += et
            de += et  # the pair's energy, for the ring term below
        else:
            tx = 0.0
            ty = 0.0
        hist[p, 0] = tx
        hist[p, 1] = ty
        # on i: pushed away from j (-n), dragged along j's relative tangential motion (+ft)
        f[i, 0] += -fn * nx + ft_x
        f[i, 1] += -fn * ny + ft_y
        f[j, 0] -= -fn * nx + ft_x
        f[j, 1] -= -fn * ny + ft_y
        if axisym:
            # ring-ring contact acts over the circumference pi (r_i + r_j): its energy grows
            # with the radii at a fixed overlap, and -dE/dr_i = -E / (r_i + r_j) pulls both
            # rings towards the axis (without it, rings moving out at a fixed overlap gained
            # contact energy that no force paid for: docs/theory.md §10.1)
            fr = -de / (x[i, 0] + x[j, 0])
            f[i, 0] += fr
            f[j, 0] += fr
    return e, fric, damp


@njit(cache=True)
def spring_dashpot_coulomb(x, v, f, mass, pairs, pair_range, hist, kappa, energy, params,
                           dt, pair_schedule):
    """Forces of every candidate pair closer than its contact range (pair_range [m], set by the
    engine at every rebuild, docs/theory.md §10.2); returns the contact potential energy [J].

    params: 0 axisymmetric flag, 1 contact range 2R (centre distance) [m], 2 damping ratio
    zeta, 3 friction coefficient mu, 4 tangential / normal stiffness, 5 thickness [m], 6 Hertz
    flag.
    Normal: f_n = k_n delta (or k_n delta^1.5 / sqrt(delta_ref) with Hertz) - c v_n, never
    attractive, with k_n the series of the two eq. (1) half-link stiffnesses (kappa, per unit
    out-of-plane measure) times the measure (2 pi r_mid for rings, the thickness in plane strain)
    and c = 2 zeta sqrt(k_n m_eff). Tangential: an incremental spring xi (hist, relative
    tangential displacement of j against i) rotated into the current tangent at every step
    (objective), capped at mu f_n (Cundall-Strack). Friction dissipation goes to energy[7]: in a
    step that slips, the spring energy lost plus the trapezoidal work of the spring force on the
    relative motion (what the step integrates), and the energy a pair's spring holds when the
    pair lets go (it forgets its spring); damping dissipation to energy[5].

    ``pair_schedule``: ``schedule.link_schedule(pairs)``, which the engine makes at every call of
    its run (the list changes only between chunks). The pairs run in its chunks, colour by
    colour, and the energies are added per chunk in chunk order, as in the parallel variant:
    forces, histories and energies are the same bit for bit at any thread count.
    """
    start, order, cptr, _ = pair_schedule
    part = np.zeros((order.shape[0], 3))
    for col in range(cptr.shape[0] - 1):
        for q in range(cptr[col], cptr[col + 1]):
            c = order[q]
            part[c, 0], part[c, 1], part[c, 2] = _pairs2(start[c], start[c + 1], x, v, f, mass,
                                                         pairs, pair_range, hist, kappa,
                                                         params, dt)
    return _book(part, energy)


@njit(parallel=True)
def spring_dashpot_coulomb_parallel(x, v, f, mass, pairs, pair_range, hist, kappa, energy,
                                    params, dt, pair_schedule):
    """:func:`spring_dashpot_coulomb` with the chunks of a colour on the threads (bit-identical
    to it at any thread count: the same additions into every element in the same order)."""
    start, order, cptr, _ = pair_schedule
    part = np.zeros((order.shape[0], 3))
    for col in range(cptr.shape[0] - 1):
        for q in prange(cptr[col], cptr[col + 1]):
            c = order[q]
            part[c, 0], part[c, 1], part[c, 2] = _pairs2(start[c], start[c + 1], x, v, f, mass,
                                                         pairs, pair_range, hist, kappa,
                                                         params, dt)
    return _book(part, energy)


@njit(cache=True)  # once per chunk: compiled once, shared by both kernels
def _pairs3(lo, hi, x, v, f, mass, pairs, pair_range, hist, kappa, params, dt):
    """The 3D law over the pairs lo:hi in order: (contact potential, friction dissipation,
    damping dissipation) of those pairs [J]."""
    zeta = params[2]
    mu = params[3]
    kt_ratio = params[4]
    hertz = params[6] > 0.0
    e = 0.0
    fric = 0.0
    damp = 0.0
    for p in range(np.uint64(lo), np.uint64(hi)):  # unsigned: no wraparound test per access
        i = np.uint64(pairs[p, 0])
        j = np.uint64(pairs[p, 1])
        dx = x[j, 0] - x[i, 0]
        dy = x[j, 1] - x[i, 1]
        dz = x[j, 2] - x[i, 2]
        d = math.sqrt(dx * dx + dy * dy + dz * dz)
        rng = pair_range[p]
        if d >= rng:
            if mu > 0.0 and (hist[p, 0] != 0.0 or hist[p, 1] != 0.0 or hist[p, 2] != 0.0):
                kt = kt_ratio * kappa[i] * kappa[j] / (kappa[i] + kappa[j])
                fric += 0.5 * kt * (hist[p, 0] * hist[p, 0] + hist[p, 1] * hist[p, 1]
                                    + hist[p, 2] * hist[p, 2])
            hist[p, 0] = 0.0
            hist[p, 1] = 0.0
            hist[p, 2] = 0.0
            continue
        nx = dx / d
        ny = dy / d
        nz = dz / d
        delta = rng - d
        kn = kappa[i] * kappa[j] / (kappa[i] + kappa[j])
        meff = mass[i] * mass[j] / (mass[i] + mass[j])
        dvx = v[j, 0] - v[i, 0]
        dvy = v[j, 1] - v[i, 1]
        dvz = v[j, 2] - v[i, 2]
        vn = dvx * nx + dvy * ny + dvz * nz
        fn, kn, de, dd = normal_force(kn, delta, rng, vn, meff, zeta, dt, hertz)
        e += de
        damp += dd
        tx = hist[p, 0]
        ty = hist[p, 1]
        tz = hist[p, 2]
        ft_x = 0.0
        ft_y = 0.0
        ft_z = 0.0
        if mu > 0.0:
            # the old spring rotated into the current tangent plane, its length kept
            mag = math.sqrt(tx * tx + ty * ty + tz * tz)
            proj = tx * nx + ty * ny + tz * nz
            tx -= proj * nx
            ty -= proj * ny
            tz -= proj * nz
            m2 = math.sqrt(tx * tx + ty * ty + tz * tz)
            if m2 > 0.0:
                tx *= mag / m2
                ty *= mag / m2
                tz *= mag / m2
            ox = tx
            oy = ty
            oz = tz
            dux = (dvx - vn * nx) * dt
            duy = (dvy - vn * ny) * dt
            duz = (dvz - vn * nz) * dt
            tx += dux
            ty += duy
            tz += duz
            kt = kt_ratio * kn
            ft_x = kt * tx
            ft_y = kt * ty
            ft_z = kt * tz
            ft = math.sqrt(ft_x * ft_x + ft_y * ft_y + ft_z * ft_z)
            cap = mu * fn
            if ft > cap:
                scale = cap / ft
                ft_x *= scale
                ft_y *= scale
                ft_z *= scale
                tx *= scale
                ty *= scale
                tz *= scale
                fric += 0.5 * kt * ((ox * ox + oy * oy + oz * oz) - (tx * tx + ty * ty + tz * tz)
                                    + (ox + tx) * dux + (oy + ty) * duy + (oz + tz) * duz)
            e += 0.5 * kt * (tx * tx + ty * ty + tz * tz)
        else:
            tx = 0.0
            ty = 0.0
            tz = 0.0
        hist[p, 0] = tx
        hist[p, 1] = ty
        hist[p, 2] = tz
        f[i, 0] += -fn * nx + ft_x
        f[i, 1] += -fn * ny + ft_y
        f[i, 2] += -fn * nz + ft_z
        f[j, 0] -= -fn * nx + ft_x
        f[j, 1] -= -fn * ny + ft_y
        f[j, 2] -= -fn * nz + ft_z
    return e, fric, damp


@njit(cache=True)
def spring_dashpot_coulomb3(x, v, f, mass, pairs, pair_range, hist, kappa, energy, params,
                            dt, pair_schedule):
    """The 3D law (docs/theory.md §11.8): :func:`spring_dashpot_coulomb` with three components.

    params as in 2D (0 axisymmetric flag and 5 thickness unused: the FCC half-link stiffness
    kappa [N/m] is the whole element's). Normal: f_n = k_n delta (or Hertz) - c v_n, never
    attractive, k_n = kappa_i kappa_j / (kappa_i + kappa_j). Tangential: a 3-component
    incremental spring xi (hist[:, 0:3], relative tangential displacement of j against i
    [m]) projected onto the current tangent plane and rescaled to its old length at every step
    (objective), incremented by the relative tangential motion, capped at mu f_n. Friction
    dissipation to energy[7] (what a slipping step integrates, plus the energy a pair's spring
    holds when the pair lets go), damping dissipation to energy[5]; returns the contact
    potential 1/2 k_n delta^2 (or 2/5 f_n delta) + 1/2 k_t |xi|^2 [J].
    """
    start, order, cptr, _ = pair_schedule
    part = np.zeros((order.shape[0], 3))
    for col in range(cptr.shape[0] - 1):
        for q in range(cptr[col], cptr[col + 1]):
            c = order[q]
            part[c, 0], part[c, 1], part[c, 2] = _pairs3(start[c], start[c + 1], x, v, f, mass,
                                                         pairs, pair_range, hist, kappa,
                                                         params, dt)
    return _book(part, energy)


@njit(parallel=True)
def spring_dashpot_coulomb3_parallel(x, v, f, mass, pairs, pair_range, hist, kappa, energy,
                                     params, dt, pair_schedule):
    """:func:`spring_dashpot_coulomb3` with the chunks of a colour on the threads
    (bit-identical to it at any thread count)."""
    start, order, cptr, _ = pair_schedule
    part = np.zeros((order.shape[0], 3))
    for col in range(cptr.shape[0] - 1):
        for q in prange(cptr[col], cptr[col + 1]):
            c = order[q]
            part[c, 0], part[c, 1], part[c, 2] = _pairs3(start[c], start[c + 1], x, v, f, mass,
                                                         pairs, pair_range, hist, kappa,
                                                         params, dt)
    return _book(part, energy)
