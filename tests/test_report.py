"""``rpcsym report`` writes the expected files (quick grids), and its errors are one line with exit 2."""
import json
import re

import pytest

from rpcsym import reference
from rpcsym.cli.main import main
from rpcsym.report import ReportOptions, modes_comparison, write_report
from rpcsym.studies import study_names


@pytest.fixture(scope="module")
def report_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    assert main(["report", "--out", str(out), "--quick", "--no-progress"]) == 0
    return out


def test_report_files(report_dir):
    expected = {"index.md", "modes.md", "modes.json", "modes.png", "trim.png", "trim.csv", "parameters.md",
                "summary.md"}
    for name in study_names():
        expected |= {f"study_{name}.png", f"{name}.json", f"{name}_critical_gain.csv", f"{name}_bode.csv",
                     f"{name}_branches.csv"}
    present = {p.name for p in report_dir.iterdir()}
    assert expected <= present, sorted(expected - present)
    for name in expected:
        assert (report_dir / name).stat().st_size > 0, name
    for name in (n for n in expected if n.endswith(".png")):
        assert (report_dir / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_index_links_everything(report_dir):
    text = (report_dir / "index.md").read_text()
    links = set(re.findall(r"\]\(([^)]+)\)", text))
    for link in links:
        assert (report_dir / link).exists(), link
    for name in study_names():
        assert f"study_{name}.png" in links and f"{name}.json" in links
    assert {"modes.md", "trim.png", "summary.md", "parameters.md"} <= links


def test_modes_table_beside_reference(report_dir):
    text = (report_dir / "modes.md").read_text()
    for ref in (reference.TABLE2, reference.TABLE3):
        for m in ref:
            assert f"{m.real:.4f}" in text, m
    doc = json.loads((report_dir / "modes.json").read_text())
    assert [r["name"] for r in doc["residualized"]] == [m.name for m in reference.TABLE3]
    assert [r["name"] for r in doc["rigid"]] == [m.name for m in reference.TABLE2]


def test_modes_comparison_matches_modes():
    import rpcsym

    cmp = modes_comparison()
    ms = rpcsym.Rotorcraft(residualize=True).modes()
    for row in cmp["residualized"]:
        mode = ms.get(row["name"])
        if mode is not None:
            assert row["ours"]["real"] == pytest.approx(mode.eigenvalue.real, rel=1e-12)
            assert abs(row["ours"]["imag"]) == pytest.approx(abs(mode.eigenvalue.imag), rel=1e-12)
            if row["paper"]["damping"] is not None and row["ours"]["damping"] is not None:
                assert row["d_damping_points"] == pytest.approx(
                    100 * (row["ours"]["damping"] - row["paper"]["damping"]), abs=1e-12)


def test_study_subset_api(tmp_path):
    index = write_report(tmp_path, options=ReportOptions.quick(["lag_damper"]), progress=False)
    assert index == tmp_path / "index.md"
    assert (tmp_path / "study_lag_damper.png").exists() and not (tmp_path / "study_pilots.png").exists()


def _one_line_error(capsys, argv):
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err
    return err


def test_report_unwritable(capsys, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert "not writable" in _one_line_error(capsys, ["report", "--quick", "--no-progress",
                                                      "--out", str(blocker / "x")])


def test_report_unknown_study(capsys, tmp_path):
    err = _one_line_error(capsys, ["report", "--quick", "--study", "nope", "--out", str(tmp_path)])
    assert "valid:" in err
