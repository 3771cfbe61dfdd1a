"""Contracts of the mechanical kinds: link law, strain recovery, failure, contact, boundary.

Every model's ``setup(ctx)`` returns an :class:`impactdem.interfaces.Setup` (arrays, kernels,
derived quantities); the members below are what the engine calls beyond that.
"""

from __future__ import annotations

from . import missing_members, simple_contract

#: A link law: ``setup`` contributes the force kernels (a per-link body in phase ``link``, the
#: engine writes the loop, or whole kernels in phase ``internal``); ``stable_nu`` is the Poisson
#: range where it is stable. Optional: ``needs_strain_recovery(space) -> bool`` (default False),
#: ``needs_stress`` (default False: the material's stress update is not run).
link_law_problems = simple_contract(
    ("stable_nu", "class attribute (lo, hi]: Poisson ratios where the law is stable"),
)


def strain_recovery_problems(cls) -> list[str]:
    """A strain recovery shares the CSR operator ``strain.ptr/idx/grad/sign/flag`` and ``F`` from
    ``setup`` and, to follow failure, ``rebuild(lattice, shared, intact, broken_links) -> dict``
    with the operator after links broke (checked when a failure model is used)."""
    return missing_members(cls, [("setup", "method setup(ctx) -> Setup sharing strain.*")])


#: A failure criterion: kernels in phase ``failure`` (after the forces of every step) that clear
#: ``intact[l]``, set ``break_time[l]`` and ``break_mode[l]`` (codes in ``modes``) and return the
#: number of links they broke; the engine then stops the compiled chunk and handles the event.
failure_problems = simple_contract(
    ("modes", "class attribute: dict break-mode code (int > 0) -> name"),
)

#: A contact law: kernels in phase ``contact`` over the candidate pairs ``contact.pairs`` that the
#: engine's neighbour search maintains; ``cutoff(ctx)`` is the interaction range [m] between
#: element centres and ``history_width`` the per-pair state columns (tangential spring).
contact_problems = simple_contract(
    ("cutoff", "method cutoff(ctx) -> contact range between centres [m]"),
    ("history_width", "class attribute: number of per-pair state columns"),
)

#: A boundary condition: kernels in phases ``boundary`` (forces) or ``constrain`` (velocities).
boundary_problems = simple_contract()

#: A body force (gravity, ...): kernels in phase ``boundary``.
body_force_problems = simple_contract()
