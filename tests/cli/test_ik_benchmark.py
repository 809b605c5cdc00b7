"""``smarthand ik-benchmark``: the table and the JSON record of every method on held-out targets."""

import json

from smarthand.cli.main import main


def test_ik_benchmark_table_and_json(tmp_path, capsys):
    out = tmp_path / "ik.json"
    assert main(["ik-benchmark", "--n-targets", "30", "--ga-targets", "3", "--out", str(out)]) == 0
    rows = json.loads(out.read_text())["rows"]
    by = {(r["finger"], r["method"]): r for r in rows}
    assert by["thumb", "analytic"]["position_max_m"] < 1e-12
    assert by["index", "newton"]["position_max_m"] < 1e-12
    assert by["index", "ga"]["n_targets"] == 3 and by["index", "ga"]["position_max_m"] < 1e-7
    assert by["index", "anfis"]["position_rms_m"] < 1e-5  # the aim; the paper reports 1e-4
    assert "| index | anfis |" in capsys.readouterr().out
