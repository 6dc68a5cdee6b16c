"""The command line on the shipped scenarios, the plot functions, and the stubs."""

import csv
import json
import subprocess
import sys

import pytest

import formation
from formation import cli, plot

FIELDS = ["scenario", "robots", "shapes", "adjusted", "contacts", "min_obstacle_clearance_m",
          "min_separation_m", "limit_violations", "duration_s", "plan_us"]


@pytest.mark.parametrize("name,shapes", [("a", "wedge>column>wedge"), ("b", "wedge>narrow>wedge")])
def test_cli_runs_the_shipped_scenarios(repo, tmp_path, name, shapes):
    out = tmp_path / name
    r = subprocess.run([sys.executable, "-m", "formation", "run", str(repo / f"examples/scenario_{name}.toml"), "--out", str(out)],
                       capture_output=True, text=True, check=True)
    last = r.stdout.strip().splitlines()[-1].split()
    assert last[0] == "formation"
    fields = dict(kv.split("=", 1) for kv in last[1:])
    assert list(fields) == FIELDS
    assert fields["shapes"] == shapes and fields["contacts"] == "0" and fields["limit_violations"] == "0"
    with open(out / "trajectories.csv") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["robot", "t", "x", "y", "theta", "v", "omega"]
    assert {r[0] for r in rows[1:]} == {"R1", "R2", "R3"}
    summary = json.loads((out / "summary.json").read_text())
    assert summary["contacts"] == 0 and summary["shapes"] == shapes.split(">")
    for fig in summary["figures"]:
        assert (out / fig).stat().st_size > 1000


def test_shipped_maps_equal_the_paper_maps(repo):
    for name in "AB":
        shipped = formation.load_map(repo / f"examples/maps/corridor_{name.lower()}.yaml")
        code, *_ = formation.paper_scenario(name)
        assert (shipped.occupied() == code.occupied()).all()


def test_cli_reports_bad_scenarios(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('map = "nowhere.map"\nstart = [0, 0, 0]\n')
    with pytest.raises(formation.MapFileError, match="missing key 'goal'"):
        cli.load_scenario(str(bad))
    bad.write_text('map = "nowhere.map"\nstart = [0, 0, 0]\ngoal = [1, 1, 0]\n')
    r = subprocess.run([sys.executable, "-m", "formation", "run", str(bad), "--out", str(tmp_path / "o")], capture_output=True, text=True)
    assert r.returncode == 1 and "MapFileError" in r.stderr and "Traceback" not in r.stderr


def test_plots_write_files(tmp_path):
    m, f, s, g = formation.paper_scenario("B")
    p = formation.plan_formation(m, f, s, g)
    files = plot.save_figures(p, m, tmp_path, prefix="b_")
    assert all((tmp_path / f.split("/")[-1]).stat().st_size > 1000 for f in files)
    plot.animate(p, m, tmp_path / "b.gif", fps=4)
    assert (tmp_path / "b.gif").read_bytes()[:3] == b"GIF"


def test_stubs_match_the_native_module():
    from mypy import stubtest

    code = stubtest.test_stubs(stubtest.parse_options(["formation._formation", "--ignore-missing-stub"]))
    assert code == 0
