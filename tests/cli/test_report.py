"""``smarthand report DIR``: the report rebuilt from an output directory's files, written whole or not at all.

Oracles: the directory before and after (nothing else written or changed, nothing half-written on a
refusal), the output marker's list (``--force`` still recognises the directory as smarthand's), and the
command line's contract (one ``smarthand: error:`` line naming DIR, exit code 2, no traceback).
"""

import json
import re
import shutil

import pytest

from smarthand.cli.atomic import MARKER, refuse_existing
from smarthand.cli.main import main

pytest.importorskip("plotly", reason="the report needs Plotly: pip install 'smarthand[report]'")


def _tree(directory):
    return {p.relative_to(directory).as_posix(): p.read_bytes() for p in sorted(directory.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def short_dir(tmp_path_factory):
    """The paper's study over 0-4 s, as reproduce writes it."""
    base = tmp_path_factory.mktemp("short")
    config = base / "short.toml"
    config.write_text("[simulation]\ntf = 4.0\n")
    out = base / "out"
    assert main(["reproduce", "--out", str(out), "--config", str(config)]) == 0
    return out


@pytest.fixture
def out_dir(short_dir, tmp_path):
    d = tmp_path / "out"
    shutil.copytree(short_dir, d)
    return d


def test_reproduce_wrote_the_report_and_listed_it_in_the_marker(short_dir):
    page = short_dir / "report.html"
    html = page.read_text(encoding="utf-8")
    assert html.startswith("<!DOCTYPE html>") and "<title>smarthand report: out</title>" in html
    marker = json.loads((short_dir / MARKER).read_text())
    assert marker["files"]["report.html"] == page.stat().st_size


def test_report_writes_the_page_and_lists_it_in_the_marker(out_dir, capsys):
    (out_dir / "report.html").unlink()  # reproduce wrote one: rebuild it from the files alone
    before = _tree(out_dir)
    assert main(["report", str(out_dir)]) == 0
    stdout = capsys.readouterr().out
    page = out_dir / "report.html"
    assert f"wrote {page}" in stdout and "needs no network" in stdout
    html = page.read_text(encoding="utf-8")
    assert html.startswith("<!DOCTYPE html>") and html.rstrip().endswith("</html>")
    after = _tree(out_dir)
    assert set(after) == set(before) | {"report.html"}  # nothing else written, no temporary left
    assert all(after[k] == before[k] for k in before if k != MARKER)  # nothing else changed
    marker = json.loads(after[MARKER])
    assert marker["files"]["report.html"] == page.stat().st_size
    refuse_existing([out_dir], force=True)  # reproduce --force may still replace the directory


def test_the_rebuilt_report_is_the_one_reproduce_wrote(out_dir):
    written = (out_dir / "report.html").read_bytes()
    assert main(["report", str(out_dir), "--force"]) == 0
    assert (out_dir / "report.html").read_bytes() == written  # from the files alone, the same bytes


def test_an_existing_report_is_replaced_only_with_force(out_dir, capsys):
    assert (out_dir / "report.html").is_file()  # written by reproduce
    (out_dir / "report.html").write_text("mine")
    capsys.readouterr()
    assert main(["report", str(out_dir)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "already exists; pass --force to replace it" in err
    assert (out_dir / "report.html").read_text() == "mine"
    assert main(["report", str(out_dir), "--force"]) == 0
    assert (out_dir / "report.html").read_text().startswith("<!DOCTYPE html>")


def test_out_writes_elsewhere_and_leaves_the_directory_alone(out_dir, tmp_path):
    before = _tree(out_dir)
    target = tmp_path / "sent.html"
    assert main(["report", str(out_dir), "--out", str(target)]) == 0
    assert target.read_text(encoding="utf-8").startswith("<!DOCTYPE html>")
    assert _tree(out_dir) == before


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (
            lambda d: d / "missing",
            r"DIR must be an output directory of smarthand reproduce, smarthand study or smarthand grasp "
            r"\(holding metrics.json, study.json or grasp.json\), got '.*missing', which does not exist",
        ),
        (lambda d: d, r"DIR must be an output directory .*, which holds none of them"),
        (lambda d: (d / "metrics.json").write_text("{") and d, r"DIR '.*': metrics.json must be JSON, got an error"),
    ],
)
def test_a_directory_that_is_not_an_output(tmp_path, capsys, make, match):
    d = tmp_path / "d"
    d.mkdir()
    target = make(d)
    before = _tree(tmp_path)
    assert main(["report", str(target)]) == 2
    err = capsys.readouterr().err
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("smarthand: error: DIR") and "Traceback" not in err
    assert re.search(match, lines[0]), lines[0]
    assert _tree(tmp_path) == before  # nothing written


def test_a_missing_run_is_named_and_nothing_is_written(out_dir, capsys):
    (out_dir / "runs" / "lqr_index.csv").unlink()
    before = _tree(out_dir)
    assert main(["report", str(out_dir)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("smarthand: error: DIR ") and err.count("\n") == 1
    assert "run 'lqr/index': expected its time series in runs/lqr_index.csv, which is missing" in err
    assert _tree(out_dir) == before and not list(out_dir.parent.glob(".*partial*"))


def test_help_lists_the_command(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    assert "report" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        main(["report", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "DIR" in text and "--out" in text and "--force" in text and "without simulating" in text


def test_a_command_writing_into_its_temporary_directory_gives_the_final_name(out_dir, tmp_path):
    from smarthand.cli.report import write_report

    tmp = tmp_path / ".results.partial-abc-1-xyz"  # as atomic_directory names it
    shutil.copytree(out_dir, tmp)
    (tmp / MARKER).unlink()  # written at the commit, after the report
    (tmp / "report.html").unlink()  # not yet written when the command calls write_report
    path = write_report(tmp, name="results")
    html = path.read_text(encoding="utf-8")
    assert path == tmp / "report.html" and "<title>smarthand report: results</title>" in html
    assert tmp.name not in html
