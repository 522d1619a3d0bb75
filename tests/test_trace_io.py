"""Traces: schema round trip, incremental writing, truncated tails, show and plot."""

import json

import pytest

from hanoi_tamp.execution import EpisodeGoal, Fault, run_episode
from hanoi_tamp.planning import hanoi_problem
from hanoi_tamp.trace import TraceFileError, TraceWriter, read_trace
from hanoi_tamp.trace.plot import plot_trace
from hanoi_tamp.trace.schema import (
    TRACE_VERSION,
    HeaderRecord,
    ReplanRecord,
    SkillEndRecord,
    StateSampleRecord,
)
from hanoi_tamp.trace.show import timeline
from hanoi_tamp.world.instance import sample_instance


def header(**kw):
    return HeaderRecord(
        world="symbolic", planner="pyperplan", goal_source="<x>", goal_pddl="(and)", max_replans=1
    ).model_copy(update=kw)


@pytest.fixture(scope="module")
def episode_trace(tmp_path_factory):
    path = tmp_path_factory.mktemp("trace") / "episode.jsonl"
    result = run_episode(
        sample_instance(0),
        EpisodeGoal.from_problem(hanoi_problem(3)),
        world="symbolic",
        trace=path,
        faults=[Fault("pickup", 2, "fail", reason="grasp slipped")],
    )
    return path, result


def test_episode_trace_round_trips(episode_trace):
    path, result = episode_trace
    trace = read_trace(path)
    assert trace.header.version == TRACE_VERSION and trace.header.seed == 0
    assert "l1" in trace.header.locations and trace.header.instance["seed"] == 0
    assert trace.result == result.model_copy(update={"wall_time": trace.result.wall_time})
    assert [r.number for r in trace.of_type(ReplanRecord)] == [1]
    ends = list(trace.of_type(SkillEndRecord))
    assert len(ends) == len(result.skills)
    samples = list(trace.of_type(StateSampleRecord))
    assert samples and samples[-1].boxes_true is not None
    assert samples[-1].time == pytest.approx(result.sim_time)


def test_writer_flushes_every_line(tmp_path):
    path = tmp_path / "t.jsonl"
    writer = TraceWriter(path)
    writer(header())
    # Not closed yet: the line is already on disk.
    assert json.loads(path.read_text().splitlines()[0])["type"] == "header"
    writer.close()


def test_interrupted_trace_keeps_its_lines(tmp_path, episode_trace):
    full = episode_trace[0].read_text().splitlines()
    cut = tmp_path / "cut.jsonl"
    cut.write_text("\n".join(full[:40]) + "\n" + full[40][:25])
    trace = read_trace(cut)
    assert trace.truncated and trace.result is None
    assert len(trace.records) == 40
    text = timeline(trace)
    assert "did not reach its end" in text and "interrupted" in text


def test_reader_names_file_and_line_of_a_bad_record(tmp_path):
    path = tmp_path / "bad.jsonl"
    path.write_text(header().model_dump_json() + "\n" + '{"type": "plan", "number": "x"}\n')
    with pytest.raises(TraceFileError, match=r"bad.jsonl:2"):
        read_trace(path)


def test_reader_refuses_other_versions_and_headerless_files(tmp_path):
    path = tmp_path / "v.jsonl"
    path.write_text(header(version=99).model_dump_json() + "\n")
    with pytest.raises(TraceFileError, match="version 99"):
        read_trace(path)
    path.write_text('{"type": "note", "message": "hi"}\n')
    with pytest.raises(TraceFileError, match="header"):
        read_trace(path)
    with pytest.raises(TraceFileError, match="not found"):
        read_trace(tmp_path / "missing.jsonl")


def test_timeline_shows_actions_outcomes_states_and_replans(episode_trace):
    text = timeline(read_trace(episode_trace[0]))
    assert "plan 0 (initial, pyperplan-opt): 28 actions, 7 moves" in text
    assert "FAILED at skill" in text and "grasp slipped" in text
    assert "replan 1 after skill" in text
    assert "l3 [b3 b2 b1] · hand empty" in text
    assert "result: goal reached" in text


def test_plot_writes_a_png(tmp_path, episode_trace):
    out = plot_trace(read_trace(episode_trace[0]), tmp_path / "p.png")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert out.stat().st_size > 20_000
