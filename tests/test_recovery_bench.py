"""The recovery benchmark's verdicts, on hand-made episode records."""

from types import SimpleNamespace as NS

from benchmarks import recovery_bench as rb


def result(success=True, events=(), replans=()):
    return NS(success=success, events=list(events), replans=list(replans))


def knocked(at=100.0):
    return NS(applied_at=at, box="b1")


def pickup_end(time, action, outcome="success", invocation=9):
    return NS(
        type="skill_end",
        time=time,
        kind="pickup",
        action=action,
        outcome=outcome,
        reason="",
        invocation=invocation,
    )


def test_a_knock_counts_as_recovered_only_with_the_box_picked_up_again_and_the_goal():
    came_down = [NS(time=101.0, kind="collapse", detail="b1 fell off b2")]
    replans = [NS(time=150.0)]
    records = [pickup_end(160.0, "(pickup b1 spot-b1)")]
    ok, why = rb.check_knock(knocked(), records, result(True, came_down, replans))
    assert ok, why
    # The box picked up from its tower again (never knocked down) is no recovery.
    ok, why = rb.check_knock(knocked(), [pickup_end(160.0, "(unstack b1 b2 l2)")], result(True))
    assert not ok and "came down: no" in why and "picked up again from a spot: no" in why
    ok, why = rb.check_knock(knocked(), records, result(False, came_down, replans))
    assert not ok and "goal reached: no" in why


def test_a_dropout_passes_when_the_pickup_it_blinded_succeeds():
    start = NS(type="skill_start", time=50.0, kind="pickup", invocation=5)
    blinded = NS(applied_at=50.0)
    ok, _ = rb.check_dropout(blinded, [start, pickup_end(60.0, "(x)", invocation=5)], result())
    assert ok
    failed = pickup_end(54.0, "(x)", outcome="failure", invocation=5)
    assert not rb.check_dropout(blinded, [start, failed], result())[0]


def test_a_push_fails_on_a_fall_soon_after_it_and_every_check_needs_the_disturbance():
    pushed = NS(applied_at=30.0)
    assert rb.check_push(pushed, [], result(False, [NS(time=80.0, kind="fall")]))[0]
    ok, why = rb.check_push(pushed, [], result(False, [NS(time=31.5, kind="fall")]))
    assert not ok and why == "fell 1.5 s after the push"
    never = NS(applied_at=None, box="b1")
    for check in rb.CHECKS.values():
        assert check(never, [], result()) == (
            False,
            "the episode ended before the disturbance was due",
        )
