"""Per-step failure checks (phase ``failure``; docs/theory.md §9). Each clears ``intact[l]``,
records ``break_time[l]`` and ``break_mode[l]`` and returns the number of links it broke."""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ...engine.schedule import unpack_rows_schedule
from ..wall_candidates import CHUNKS

#: Break-mode codes written to ``break_mode`` (0: intact). Hoop cracking is an element event
#: (``hoop_time``), not a link break.
TENSION, COMPRESSION = 1, 2

#: A cohesive link softened to this scale breaks: it carries nothing, but one whose opening
#: stalls short of rho_c (the crack opened beside it, or its faces rotated shut) would otherwise
#: stay a link and keep the fragments joined; its last 0.1 % is released at once.
RESIDUAL_SCALE = 1e-3


@njit(cache=True)
def _break(l, t, mode, intact, break_time, break_mode):
    intact[l] = 0
    break_time[l] = t
    break_mode[l] = mode


@njit(cache=True)
def crush(i, t, eptr, elid, intact, break_time, break_mode):
    """Element i fails in compression: every intact link of it breaks (mode 2); returns how
    many (2D and 3D, kernels3d.py)."""
    nb = 0
    for k in range(eptr[i], eptr[i + 1]):
        l = elid[k]
        if intact[l]:
            _break(l, t, COMPRESSION, intact, break_time, break_mode)
            nb += 1
    return nb


@njit(cache=True)  # once per chunk: compiled once, shared by both kernels
def _virial_chunk(lo, hi, x, links, intact, link_f, sigma):
    """Add sym(f_l (x) d_l) of the intact links lo:hi into sigma of both ends, (00, 11, 01)."""
    for l in range(np.uint64(lo), np.uint64(hi)):  # unsigned: no wraparound test per access
        if intact[l] == 0:
            continue
        i = np.uint64(links[l, 0])
        j = np.uint64(links[l, 1])
        dx = x[j, 0] - x[i, 0]
        dy = x[j, 1] - x[i, 1]
        fx = link_f[l, 0]
        fy = link_f[l, 1]
        # the force on i is (fx, fy) along +d (tension pulls i towards j): f (x) d counts twice
        s00 = fx * dx
        s11 = fy * dy
        s01 = 0.5 * (fx * dy + fy * dx)
        sigma[i, 0] += s00
        sigma[i, 1] += s11
        sigma[i, 2] += s01
        sigma[j, 0] += s00
        sigma[j, 1] += s11
        sigma[j, 2] += s01


@njit(cache=True)  # once per chunk: compiled once, shared by both kernels
def _virial_finish(lo, hi, x, X, volume, F, sigma, params):
    """sigma of elements lo:hi from their link sums: the 1 / (2 V_i) and the out-of-plane /
    hoop terms. (Over a range: a call per element cost 5x the loop in the serial kernel.)"""
    lam = params[0]
    mu = params[1]
    axisym = params[2] > 0.0
    for i in range(lo, hi):
        c = 0.5 / volume[i]
        sigma[i, 0] *= c
        sigma[i, 1] *= c
        sigma[i, 2] *= c
        if axisym:
            tr = F[i, 0, 0] + F[i, 1, 1] - 2.0
            eth = x[i, 0] / X[i, 0] - 1.0
            sigma[i, 0] += lam * eth
            sigma[i, 1] += lam * eth
            sigma[i, 3] = lam * (tr + eth) + 2.0 * mu * eth
        else:  # plane strain: sigma_zz = nu (sigma_xx + sigma_yy)
            sigma[i, 3] = 0.5 * lam / (lam + mu) * (sigma[i, 0] + sigma[i, 1])


@njit(cache=True)
def virial_stress(x, X, links, intact, link_f, volume, F, sigma, params, schedule):
    """Element stress of link-force laws from the link forces (returns 0 breaks):
    sigma_i = sym(sum_l f_l (x) d_l) / (2 V_i), f_l the link's force on its first element and
    d_l = x_j - x_i (both ends get the same term), written as (00, 11, 01, out-of-plane). For an
    affine deformation of the lattice it is the continuum stress the link stiffnesses were
    derived from (docs/theory.md §9). The links carry the plane-strain part; params = (lambda,
    mu [Pa], axisymmetric flag) add what they cannot: in plane strain the out-of-plane stress
    nu (sigma_00 + sigma_11); in axisymmetry the hoop coupling lambda eps_tt on the in-plane
    diagonal and the hoop stress lambda (tr2 + eps_tt) + 2 mu eps_tt, eps_tt = r/r0 - 1, tr2
    from F (small strain, as in the link laws' hoop energy). ``schedule``: the links' race-free
    schedule (``schedule.pack_link_schedule``), whose chunks run colour by colour here and, the
    chunks of a colour on the threads, in the parallel variant: the same sigma bit for bit."""
    start, order, cptr = unpack_rows_schedule(schedule)
    sigma[:, :] = 0.0
    for col in range(cptr.shape[0] - 1):
        for q in range(cptr[col], cptr[col + 1]):
            c = order[q]
            _virial_chunk(start[c], start[c + 1], x, links, intact, link_f, sigma)
    _virial_finish(0, sigma.shape[0], x, X, volume, F, sigma, params)
    return 0


@njit(parallel=True)
def virial_stress_parallel(x, X, links, intact, link_f, volume, F, sigma, params, schedule):
    """:func:`virial_stress` with the chunks of a colour and the elements on the threads (the
    same sigma bit for bit at any thread count)."""
    start, order, cptr = unpack_rows_schedule(schedule)
    n = sigma.shape[0]
    for c in prange(CHUNKS):  # (a slice assignment here cost 15 us per call)
        for i in range(c * n // CHUNKS, (c + 1) * n // CHUNKS):
            for k in range(sigma.shape[1]):
                sigma[i, k] = 0.0
    for col in range(cptr.shape[0] - 1):
        for q in prange(cptr[col], cptr[col + 1]):
            c = order[q]
            _virial_chunk(start[c], start[c + 1], x, links, intact, link_f, sigma)
    for c in prange(CHUNKS):
        _virial_finish(c * n // CHUNKS, (c + 1) * n // CHUNKS, x, X, volume, F, sigma, params)
    return 0


@njit(cache=True)
def hoop_crack_check(sigma, free, F, P, volume, hoop_crack, hoop_time, params):
    """Smeared hoop cracking of ring elements (phase ``stress``, right after the material's
    stress update; axisymmetric stress-based laws). A ring cracks along its meridians when its
    hoop stress exceeds sigma_t (the onset, :func:`hoop_crack_onset`, sets hoop_time): it
    cannot open in theta, so the crack is smeared as a hoop crack strain c that takes the hoop
    stretch, F_tt -> F_tt / (1 + c) (the engine divides F before the stress update). At every
    force evaluation of a cracked ring c moves to zero hoop stress,
    c += P_tt,eff (1 + c) / (M F_tt,eff) with M = lambda + 2 mu (params[1]; lambda params[2]),
    never below 0 (a closed crack carries compression); P_tt and the in-plane normal stresses
    (coupling lambda) are corrected to the new c (linearised, so the forces of this evaluation
    already see it) and the stored energy is that of the corrected state,
    W - V0 (P_tt,eff dF - ½ M dF^2) with dF the drop of F_tt,eff. The energy the onset releases
    is booked as fracture by the engine (the potential before and after, as for a broken link);
    later updates follow the opening at zero hoop stress, which dissipates nothing: the trial
    energy they remove was never paid for by work. Returns the correction of the elastic
    bucket [J] (docs/theory.md §9)."""
    M = params[1]
    lam = params[2]
    released = 0.0
    for i in range(sigma.shape[0]):
        if free[i] or hoop_time[i] != hoop_time[i]:  # free, or not cracked (NaN)
            continue
        c = hoop_crack[i]
        p_eff = P[i, 2, 2]  # dW/dF_tt,eff; the force needs dW/dF_tt = p_eff / (1 + c)
        fe = F[i, 2, 2]
        c_new = max(0.0, c + p_eff * (1.0 + c) / (M * fe))
        dfe = fe * (c_new - c) / (1.0 + c)
        released += volume[i] * (p_eff * dfe - 0.5 * M * dfe * dfe)
        p_new = p_eff - M * dfe
        if p_eff != 0.0:
            sigma[i, 3] *= p_new / p_eff
        P[i, 2, 2] = p_new / (1.0 + c_new)
        # the in-plane normal stresses lose the hoop coupling lambda de_tt (small strain)
        P[i, 0, 0] -= lam * dfe
        P[i, 1, 1] -= lam * dfe
        sigma[i, 0] -= lam * dfe
        sigma[i, 1] -= lam * dfe
        hoop_crack[i] = c_new
    return -released  # added to the elastic bucket by the step (never write energy[1] here)


@njit(cache=True)
def hoop_crack_onset(t, sigma, free, hoop_time, params):
    """Phase ``failure``, after the step: rings whose hoop stress exceeds sigma_t (params[0])
    crack along their meridians (hoop_time = t). Returns how many did: the chunk then ends and
    the engine books the energy the crack releases as a topology event, at fixed positions, as
    it does for broken links (so the step that crosses sigma_t runs with the uncracked forces
    throughout, and the release is exact, not first order in dt: docs/theory.md §9)."""
    st = params[0]
    count = 0
    for i in range(sigma.shape[0]):
        if not free[i] and hoop_time[i] != hoop_time[i] and sigma[i, 3] > st:
            hoop_time[i] = t
            count += 1
    return count


@njit(cache=True)
def smallest_principal(sigma, i):
    """Smallest principal stress of element i [Pa]: the in-plane pair and the out-of-plane
    (hoop) component of sigma (00, 11, 01, out-of-plane)."""
    mean = 0.5 * (sigma[i, 0] + sigma[i, 1])
    rad = math.sqrt(0.25 * (sigma[i, 0] - sigma[i, 1]) ** 2 + sigma[i, 2] ** 2)
    return min(mean - rad, sigma[i, 3])


@njit(cache=True)
def link_tension(sigma, i, j, dx, dy, principal):
    """The tensile stress that loads link (i, j) [Pa]. With ``principal`` the largest in-plane
    principal stress of sigma_bar = ½(sigma_i + sigma_j) when the link lies within 30 degrees
    of its direction (in the hexagonal lattice every direction is within 30 degrees of a link,
    and a crack normal to it cuts exactly those links), else -inf; otherwise the normal stress
    across the link, n . sigma_bar . n (which leaves a direction between two link families up
    to 25 % stronger)."""
    s00 = 0.5 * (sigma[i, 0] + sigma[j, 0])
    s11 = 0.5 * (sigma[i, 1] + sigma[j, 1])
    s01 = 0.5 * (sigma[i, 2] + sigma[j, 2])
    d2 = dx * dx + dy * dy
    if not principal:
        return (s00 * dx * dx + 2.0 * s01 * dx * dy + s11 * dy * dy) / d2
    s1 = 0.5 * (s00 + s11) + math.sqrt(0.25 * (s00 - s11) ** 2 + s01 * s01)
    if principal_cos2(sigma, i, j, dx, dy) >= 0.75 - 1e-9:
        return s1
    return -math.inf


@njit(cache=True)
def crack_tension(sigma, i, j, dx, dy):
    """The onset stress of the ``crack`` rule [Pa]: the largest in-plane principal stress s1
    of sigma_bar = ½(sigma_i + sigma_j) when link (i, j) lies within 60 degrees of its direction
    e1, i.e. when it crosses the crack plane normal to e1 at 30 degrees or more (every link a
    crack cuts except those nearly along it), else -inf. Without trigonometry (it runs for
    every stretched link at every check): with h = ½(s00 - s11) and rad = sqrt(h^2 + s01^2),
    cos 2(b - a) = ((dx^2 - dy^2) h + 2 dx dy s01) / (d^2 rad) for link angle b and principal
    angle a, and cos^2(b - a) >= 1/4 is cos 2(b - a) >= -1/2; an isotropic sigma_bar (rad 0)
    has every direction principal."""
    s00 = 0.5 * (sigma[i, 0] + sigma[j, 0])
    s11 = 0.5 * (sigma[i, 1] + sigma[j, 1])
    s01 = 0.5 * (sigma[i, 2] + sigma[j, 2])
    h = 0.5 * (s00 - s11)
    rad = math.sqrt(h * h + s01 * s01)
    s1 = 0.5 * (s00 + s11) + rad
    if rad == 0.0:
        return s1
    cos2 = ((dx * dx - dy * dy) * h + 2.0 * dx * dy * s01) / ((dx * dx + dy * dy) * rad)
    if cos2 >= -0.5 - 2e-9:
        return s1
    return -math.inf


@njit(cache=True)
def principal_cos2(sigma, i, j, dx, dy):
    """cos^2 of the angle between link direction (dx, dy) and the largest in-plane principal
    direction e1 = (cos a, sin a) of sigma_bar = ½(sigma_i + sigma_j), tan 2a = 2 s01 /
    (s00 - s11)."""
    s00 = 0.5 * (sigma[i, 0] + sigma[j, 0])
    s11 = 0.5 * (sigma[i, 1] + sigma[j, 1])
    s01 = 0.5 * (sigma[i, 2] + sigma[j, 2])
    a = 0.5 * math.atan2(2.0 * s01, s00 - s11)
    return (dx * math.cos(a) + dy * math.sin(a)) ** 2 / (dx * dx + dy * dy)


@njit(cache=True)  # once per chunk: compiled once, shared by both kernels
def _find_crushed(lo, hi, sigma, free, sc, hit):
    """Write into hit[lo:] the elements of lo:hi (not free) with a principal stress below
    -sc [Pa]; returns how many."""
    k = lo
    for i in range(lo, hi):
        if not free[i] and smallest_principal(sigma, i) < -sc:
            hit[k] = i
            k += 1
    return k - lo


@njit(cache=True)  # once per chunk: compiled once, shared by both kernels
def _find_opened(lo, hi, x, X, links, intact, sigma, free, strength, params, hit):
    """Write into hit[lo:] the intact links of lo:hi that break in tension
    (:func:`element_stress_check`); returns how many."""
    k = lo
    for l in range(np.uint64(lo), np.uint64(hi)):  # unsigned: no wraparound test per access
        if intact[l] == 0:
            continue
        i = np.uint64(links[l, 0])
        j = np.uint64(links[l, 1])
        dx = x[j, 0] - x[i, 0]
        dy = x[j, 1] - x[i, 1]
        d2 = dx * dx + dy * dy
        if free[i] and free[j]:
            L0 = math.sqrt((X[j, 0] - X[i, 0]) ** 2 + (X[j, 1] - X[i, 1]) ** 2)
            opens = math.sqrt(d2) / L0 - 1.0 > strength[l] * params[1]
        # a link shorter than its rest length is not opened by tension (in Mode H the element
        # stresses come from F, and a non-affine squeeze can leave a link short while the
        # elements pull): it would enter contact already overlapping
        elif d2 < (X[j, 0] - X[i, 0]) ** 2 + (X[j, 1] - X[i, 1]) ** 2:
            opens = False
        else:
            opens = link_tension(sigma, i, j, dx, dy, params[2] > 0.0) > strength[l]
        if opens:
            hit[k] = l
            k += 1
    return k - lo


@njit(cache=True)  # once per chunk: compiled once, shared by both kernels
def _break_found(t, mode, hit, count, n, eptr, elid, intact, break_time, break_mode):
    """Break what the CHUNKS chunks of 0:n found (hit, count), in increasing order: crush the
    elements (mode COMPRESSION) or break the links (TENSION); returns the links broken."""
    nb = 0
    for c in range(CHUNKS):
        for q in range(c * n // CHUNKS, c * n // CHUNKS + count[c]):
            if mode == COMPRESSION:
                nb += crush(hit[q], t, eptr, elid, intact, break_time, break_mode)
            else:
                _break(hit[q], t, TENSION, intact, break_time, break_mode)
                nb += 1
    return nb


@njit(cache=True)
def element_stress_check(t, x, X, links, intact, break_time, break_mode, sigma, free, eptr,
                         elid, strength, params):
    """Stress-based laws (sigma from the element stress update). Compression first: an element
    whose smallest principal Cauchy stress (in-plane pair and the out-of-plane/hoop component)
    is below -sigma_c loses all its links (mode 2). Then tension: a link breaks (mode 1) when the
    tensile stress that loads it (:func:`link_tension`; params[2] > 0: principal) exceeds
    ``strength[l]`` [Pa]. Free elements (no strain fit) carry no stress: a link
    between two free elements breaks when its stretch d/L0 - 1 exceeds the failure strain
    strength[l] / E (params[1] = 1/E), so a crack band of free elements separates as it opens
    (a link from a free to a stressed element keeps the stress criterion: no cascade).

    The elements that crush, then the intact links that open, are found in CHUNKS fixed chunks
    (read only) and broken in increasing order; no test reads another link's state, so this is
    the loop that breaks as it tests. The parallel variant runs the chunks on the threads.
    """
    n = sigma.shape[0]
    m = links.shape[0]
    count = np.zeros(CHUNKS, dtype=np.int64)
    hit = np.empty(n, dtype=np.int64)
    for c in range(CHUNKS):
        count[c] = _find_crushed(c * n // CHUNKS, (c + 1) * n // CHUNKS, sigma, free, params[0],
                                 hit)
    nb = _break_found(t, COMPRESSION, hit, count, n, eptr, elid, intact, break_time, break_mode)
    hit = np.empty(m, dtype=np.int64)
    for c in range(CHUNKS):
        count[c] = _find_opened(c * m // CHUNKS, (c + 1) * m // CHUNKS, x, X, links, intact,
                                sigma, free, strength, params, hit)
    return nb + _break_found(t, TENSION, hit, count, m, eptr, elid, intact, break_time,
                             break_mode)


@njit(parallel=True)
def element_stress_check_parallel(t, x, X, links, intact, break_time, break_mode, sigma, free,
                                  eptr, elid, strength, params):
    """:func:`element_stress_check` with the chunks of its two searches on the threads: the
    same breaks, times and count at any thread count."""
    n = sigma.shape[0]
    m = links.shape[0]
    count = np.zeros(CHUNKS, dtype=np.int64)
    hit = np.empty(n, dtype=np.int64)
    for c in prange(CHUNKS):
        count[c] = _find_crushed(c * n // CHUNKS, (c + 1) * n // CHUNKS, sigma, free, params[0],
                                 hit)
    nb = _break_found(t, COMPRESSION, hit, count, n, eptr, elid, intact, break_time, break_mode)
    hit = np.empty(m, dtype=np.int64)
    for c in prange(CHUNKS):
        count[c] = _find_opened(c * m // CHUNKS, (c + 1) * m // CHUNKS, x, X, links, intact,
                                sigma, free, strength, params, hit)
    return nb + _break_found(t, TENSION, hit, count, m, eptr, elid, intact, break_time,
                             break_mode)


@njit(cache=True)
def _rescale_link_force(f, links, link_f, l, s_old, s_new):
    """The step's forces already hold the link at scale s_old: move them to s_new (the next
    half kick uses f; without this it would act with the old stiffness for half a step)."""
    if s_old <= 0.0:
        return
    c = (s_new - s_old) / s_old
    i = links[l, 0]
    j = links[l, 1]
    for a in range(link_f.shape[1]):
        df = c * link_f[l, a]
        f[i, a] += df
        f[j, a] -= df
        link_f[l, a] += df


@njit(cache=True)
def _soften(l, s_new, e, f, links, link_f, link_scale, onset):
    """Move link l from its scale to s_new (forces of this step included); return the energy
    released, (old scale - s_new) x e (e the unscaled link energy [J]), also recorded in
    onset[l, 4]."""
    released = (link_scale[l] - s_new) * e
    onset[l, 4] += released
    _rescale_link_force(f, links, link_f, l, link_scale[l], s_new)
    link_scale[l] = s_new
    return released


@njit(cache=True)
def cohesive_check(t, x, X, f, links, intact, break_time, break_mode, sigma, free, eptr, elid,
                   strength, link_f, link_e, link_scale, onset, energy, params):
    """Linear-softening links (link-force laws; docs/theory.md §9.4). Compression as in
    :func:`element_stress_check` (brittle). A link whose onset stress reaches strength[l] while
    stretched starts to soften (params[2]: 0 the normal stress n . sigma_bar . n, 1 and 2 the
    largest principal stress for links within 30 / 60 degrees of its direction,
    :func:`link_tension`, :func:`crack_tension`): its energy at that moment (normal and
    tangential springs), e_p = onset[l, 0], and normal stretch, onset[l, 1], are kept. Softening
    runs on the energy-equivalent opening rho = sqrt(e / e_p) (e the unscaled link energy, so
    rho = u / u_p on a normal path): the secant scale s = (rho_c - rho) / (rho (rho_c - 1)), never
    increasing, reaches zero at rho_c = G_c a_l / e_p (onset[l, 2]; a_l = onset[l, 3] the link's
    crack-area share, params[1] = G_c [J/m^2]; with params[3] > 0 the share is made isotropic at
    the onset, a_l *= (4/3) |n . e1|, e1 the principal direction of sigma_bar, so that a_l =
    (2/sqrt(3)) R w_l |n . e1|, docs/theory.md §9.4). The work of separation, e_p rho_c, is then
    G_c a_l whatever the element size and the mix of opening and sliding (with the normal stretch
    alone, the tangential springs' energy came on top: 1.4-1.7 G_c a_l per link in a notched
    bar, measured). A link that is not stretched (crack faces pressed together) does not damage.
    The released energy ds x (unscaled link energy) is fracture energy (energy[6]; per link
    in onset[l, 4] [J]). At rho >= rho_c, or once softened to RESIDUAL_SCALE, the link breaks
    (mode 1). Returns the number of links broken."""
    sc = params[0]
    nb = 0
    dissipated = 0.0
    for i in range(sigma.shape[0]):
        if free[i]:
            continue
        if smallest_principal(sigma, i) < -sc:
            for k in range(eptr[i], eptr[i + 1]):
                l = elid[k]
                if intact[l]:
                    dissipated += _soften(l, 0.0, link_e[l], f, links, link_f, link_scale, onset)
                    _break(l, t, COMPRESSION, intact, break_time, break_mode)
                    nb += 1
    for l in range(links.shape[0]):
        if intact[l] == 0:
            continue
        i = links[l, 0]
        j = links[l, 1]
        dx = x[j, 0] - x[i, 0]
        dy = x[j, 1] - x[i, 1]
        d = math.sqrt(dx * dx + dy * dy)
        L0 = math.sqrt((X[j, 0] - X[i, 0]) ** 2 + (X[j, 1] - X[i, 1]) ** 2)
        u = d - L0
        if u <= 0.0:
            continue
        e = link_e[l]
        if onset[l, 0] <= 0.0:  # not softening yet
            if e <= 0.0:
                continue
            if params[2] > 1.5:
                tension = crack_tension(sigma, i, j, dx, dy)
            else:
                tension = link_tension(sigma, i, j, dx, dy, params[2] > 0.5)
            if tension < strength[l]:
                continue
            onset[l, 0] = e
            onset[l, 1] = u
            if params[3] > 0.0:  # isotropic share of the crack normal to e1 at the onset
                onset[l, 3] *= 4.0 / 3.0 * math.sqrt(principal_cos2(sigma, i, j, dx, dy))
            onset[l, 2] = max(params[1] * onset[l, 3] / e, 1.0)  # rho_c; no snap-back
        rho = math.sqrt(e / onset[l, 0])
        rho_c = onset[l, 2]
        if rho >= rho_c or link_scale[l] <= RESIDUAL_SCALE:
            dissipated += _soften(l, 0.0, e, f, links, link_f, link_scale, onset)
            _break(l, t, TENSION, intact, break_time, break_mode)
            nb += 1
            continue
        if rho <= 1.0:
            continue
        s_new = (rho_c - rho) / (rho * (rho_c - 1.0))
        if s_new < link_scale[l]:
            dissipated += _soften(l, s_new, e, f, links, link_f, link_scale, onset)
    energy[6] += dissipated
    return nb
