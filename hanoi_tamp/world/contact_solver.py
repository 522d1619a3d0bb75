"""The physics' contact solver settings: how a box held by friction is kept from creeping.

Kept apart from the scene so that callers can name and check a solver without MuJoCo.
"""

from __future__ import annotations

from dataclasses import dataclass

from hanoi_tamp.errors import BadInputError


@dataclass(frozen=True)
class ContactSolver:
    """How the physics keeps a box held by friction from creeping (see docs/world.md).

    MuJoCo's contacts are soft: under a steady load inside the friction cone a contact
    still slides slowly.  Either the noslip pass re-solves the friction forces after the
    main solver (costly: about two thirds of a physics step with a box in the hands), or
    a high ``impratio`` makes the friction rows of elliptic cones stiffer than the normal
    ones in the main solve itself.
    """

    name: str
    impratio: float
    noslip_iterations: int


CONTACT_SOLVERS = {
    solver.name: solver
    for solver in (
        ContactSolver("noslip", impratio=10.0, noslip_iterations=10),
        ContactSolver("hard-friction", impratio=100.0, noslip_iterations=0),
    )
}
# The default since the thirteenth session: every Hanoi result since the eighth was measured
# with it, and episodes run about 1.6x faster than with the noslip pass (docs/world.md)
DEFAULT_CONTACT_SOLVER = "hard-friction"


def get_contact_solver(name: str) -> ContactSolver:
    """The named contact solver; a clear error naming the valid ones otherwise."""
    try:
        return CONTACT_SOLVERS[name]
    except KeyError:
        raise BadInputError(
            f"unknown contact solver {name!r}; valid: {', '.join(CONTACT_SOLVERS)}"
        ) from None
