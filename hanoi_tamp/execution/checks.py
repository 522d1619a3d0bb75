"""The domain's actions over a :class:`SymbolicState`: preconditions, effects, and their checks.

The executor checks each action's preconditions against the perceived state
before running its skill, and compares what it perceives afterwards with the
state the action should have produced.  These functions mirror
``domains/box_rearrangement.pddl``; ``tests/test_execution_checks.py`` pins
them to unified-planning's validator on whole plans.

One deliberate difference: ``locomotion(from, to)`` does not require the
robot to be at ``from``.  GoTo walks from wherever the robot is, and a loose
box's location (``spot-b2``) no longer exists once the box is lifted, so
asking for ``robot-at from`` would only cause needless replans.
"""

from __future__ import annotations

from hanoi_tamp.planning import GroundAction, SymbolicState

Rule = set[tuple[str, str]]
"""``(small, large)`` pairs: small may stand on large (the PDDL ``smaller`` facts)."""


def size_rule(state: SymbolicState) -> Rule:
    """The strict size order of ``state.boxes`` (smallest first) as a rule."""
    return {(a, b) for i, a in enumerate(state.boxes) for b in state.boxes[i + 1 :]}


def _arity(action: GroundAction, n: int) -> str | None:
    if len(action.args) != n:
        return f"{action.name} takes {n} arguments, got {len(action.args)}"
    return None


def precondition_failure(
    action: GroundAction, state: SymbolicState, rule: Rule | None = None
) -> str | None:
    """Why ``action`` cannot run in ``state`` (one line), or None when it can."""
    rule = size_rule(state) if rule is None else rule
    name, args = action.name, action.args
    if name == "locomotion":
        if problem := _arity(action, 2):
            return problem
        if args[1] not in state.locations:
            return f"location {args[1]} is not perceived (known: {', '.join(state.locations)})"
        return None
    expected = {"pickup": 2, "unstack": 3, "putdown": 2, "stack": 3}.get(name)
    if expected is None:
        return f"unknown action {name!r}"
    if problem := _arity(action, expected):
        return problem
    box, loc = args[0], args[-1]
    if loc not in state.towers:
        return f"{loc} is not a perceived tower location"
    if state.robot_at != loc:
        return f"robot is at {state.robot_at}, not at {loc}"
    stack = state.towers[loc]
    if name in ("pickup", "unstack"):
        if state.holding is not None:
            return f"hand is not empty (holding {state.holding})"
        if not stack or stack[-1] != box:
            where = state.tower_of(box)
            seen = f"it is at {where}" if where else "it is not in any tower"
            return f"{box} is not on top of {loc} ({loc}: {stack or 'empty'}; {seen})"
        if name == "pickup" and len(stack) != 1:
            return f"{box} is not on the floor at {loc} (it stands on {stack[-2]})"
        if name == "unstack" and (len(stack) < 2 or stack[-2] != args[1]):
            under = stack[-2] if len(stack) > 1 else "the floor"
            return f"{box} stands on {under}, not on {args[1]}"
        return None
    if state.holding != box:
        held = state.holding or "nothing"
        return f"robot holds {held}, not {box}"
    if name == "putdown":
        if stack:
            return f"{loc} is not empty ({' '.join(stack)})"
        return None
    under = args[1]
    if not stack or stack[-1] != under:
        return f"{under} is not on top of {loc} ({loc}: {stack or 'empty'})"
    if (box, under) not in rule:
        return f"{box} may not stand on {under} (size rule)"
    return None


def apply_action(action: GroundAction, state: SymbolicState) -> SymbolicState:
    """The state ``action`` leads to (its preconditions are assumed to hold)."""
    towers = {loc: list(stack) for loc, stack in state.towers.items()}
    robot_at, holding = state.robot_at, state.holding
    others = list(state.other_locations)
    name, args = action.name, action.args
    if name == "locomotion":
        robot_at = args[1]
    elif name in ("pickup", "unstack"):
        towers[args[-1]].remove(args[0])
        holding = args[0]
    elif name in ("putdown", "stack"):
        towers[args[-1]].append(args[0])
        holding = None
    else:
        raise ValueError(f"unknown action {name!r}")
    return SymbolicState(list(state.boxes), towers, robot_at, holding, others)


def _without_empty_spots(towers: dict[str, list[str]]) -> dict[str, list[str]]:
    # A loose box's location exists only while a box stands there.
    return {loc: s for loc, s in towers.items() if s or not loc.startswith("spot-")}


def effect_failure(expected: SymbolicState, observed: SymbolicState, action: GroundAction):
    """Why ``observed`` is not the state ``action`` should have produced, or None.

    Compares every tower and the grip, so a box knocked off elsewhere counts
    too; the robot's place is compared only after a locomotion.
    """
    problems: list[str] = []
    if action.name == "locomotion" and observed.robot_at != expected.robot_at:
        problems.append(f"robot is at {observed.robot_at}, expected {expected.robot_at}")
    if observed.holding != expected.holding:
        problems.append(
            f"holding {observed.holding or 'nothing'}, expected {expected.holding or 'nothing'}"
        )
    want, got = _without_empty_spots(expected.towers), _without_empty_spots(observed.towers)
    for loc in sorted(set(want) | set(got)):
        if want.get(loc, []) != got.get(loc, []):
            seen, wanted = " ".join(got.get(loc, [])), " ".join(want.get(loc, []))
            problems.append(f"{loc} has [{seen}], expected [{wanted}]")
    return "; ".join(problems) or None
