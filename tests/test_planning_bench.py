"""The planning benchmark runs end to end on a small range and writes its JSON."""

import json

from benchmarks import planning_bench


def test_small_run_writes_results(tmp_path):
    out = tmp_path / "bench.json"
    planning_bench.main(["--max-boxes", "3", "--repeats", "1", "--budget", "30", "--out", str(out)])
    data = json.loads(out.read_text())
    labels = {row["planner"] for row in data["rows"]}
    assert {"pyperplan", "pyperplan-opt", "fast-downward", "recursion"} <= labels
    for row in data["rows"]:
        assert row["status"] == "solved"
        assert row["moves"] == [7]
