"""The route benchmark runs on a layout and measures what it says."""

import json

from benchmarks import route_bench


def test_route_bench_measures_every_walk_of_a_layout(tmp_path):
    out = tmp_path / "routes.json"
    assert route_bench.main(["--instances", "1", "--out", str(out)]) == 0
    summary = json.loads(out.read_text())["summary"]
    for mode in ("goto", "goto_with_box"):
        # 3 towers: 6 ordered pairs, the first reached from the origin or either other tower.
        assert summary[mode]["routes"] == 18
        assert summary[mode]["source_gap_below_0.10"] == 0
        assert summary[mode]["third_gap"]["min"] > route_bench.NEAR[0]
