"""The command line on the shipped scenarios, the plot functions, and the stubs."""

import csv
import json
import pathlib
import re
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


def test_cli_reports_bad_scenarios(tmp_path, repo):
    bad = tmp_path / "bad.toml"
    bad.write_text('map = "nowhere.map"\nstart = [0, 0, 0]\n')
    with pytest.raises(formation.ScenarioFileError, match="key 'goal': missing"):
        cli.load_scenario(str(bad))
    bad.write_text('map = "nowhere.map"\nstart = [0, 0, 0]\ngoal = [1, 1, 0]\n')
    r = subprocess.run([sys.executable, "-m", "formation", "run", str(bad), "--out", str(tmp_path / "o")], capture_output=True, text=True)
    assert r.returncode == 1 and "ScenarioFileError" in r.stderr and "Traceback" not in r.stderr
    assert f"{bad}: line 1: key 'map'" in r.stderr and "relative to the scenario file" in r.stderr
    good_map = repo / "examples/maps/corridor_a.yaml"
    cases = [
        (f'map = "{good_map}"\nstart = [0, 0, 0]\ngoal = [1, 1]\n', "line 3: key 'goal': must be"),
        (f'map = "{good_map}"\nstart = [0, 0, 0]\ngoal = [1, 1, 0]\nspeed = 3\n', "line 4: key 'speed': unknown key"),
        (f'map = "{good_map}"\nstart = [0, 0, 0]\ngoal = [1, 1, 0]\n[planner]\n\ndt = 0.1\n', "line 6: key '[planner] dt': unknown"),
        ('map = "x"\nstart = [0, 0\n', "invalid TOML"),
    ]
    for text, match in cases:
        bad.write_text(text)
        with pytest.raises(formation.ScenarioFileError, match=re.escape(match)):
            cli.load_scenario(str(bad))
    assert issubclass(formation.ScenarioFileError, formation.InvalidInputError)
    assert not issubclass(formation.ScenarioFileError, formation.MapFileError)


def test_cli_hints_at_the_plot_extra_without_matplotlib(repo, tmp_path):
    code = ("import sys; sys.modules['matplotlib'] = None; from formation.cli import main; "
            f"sys.exit(main(['run', {str(repo / 'examples/scenario_b.toml')!r}, '--out', {str(tmp_path)!r}]))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert "and 0 figures" in r.stdout and "pip install '.[plot]'" in r.stderr


def test_figures_share_colours_keep_legends_off_the_data_and_stay_small(shared, tmp_path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    m = formation.load_map(shared / "movingai/maps/street/Berlin_1024.map") if (shared / "movingai/maps/street/Berlin_1024.map").exists() \
        else formation.load_map(shared / "movingai/maps/street/Berlin_0_512.map")
    f = formation.Formation.preset("wedge")
    p = formation.plan_formation(m, f, (96.5, 369.5, 0.0), (117.5, 371.5, 0.0), k=8, children="compass")
    img, b = plot.map_raster(m, max_pixels=100)
    assert max(img.shape) <= 100 and b == -(-max(m.width, m.height) // 100)
    # A block is occupied iff one of its cells is.
    occ = m.occupied()
    assert img[0, 0] == occ[:b, :b].any() and img.sum() >= occ.sum() / b**2
    svg = tmp_path / "paths.svg"
    plot.plot_paths(p, m, svg)
    assert svg.stat().st_size < 2_000_000 and b"<image" in svg.read_bytes()
    files = plot.save_figures(p, m, tmp_path, ext="png")
    assert [pathlib.Path(x).name for x in files] == ["paths.png", "x_t.png", "y_t.png", "v_t.png", "snapshots.png"]
    # Same colour per robot everywhere, legend outside the axes.
    colors = plot.robot_colors(p.names)
    assert len(set(colors.values())) == len(p.names)
    for draw in (lambda: plot.plot_paths(p, m, tmp_path / "a.png"), lambda: plot.plot_speed(p, tmp_path / "v.png")):
        captured = {}
        orig = plt.close
        plt.close = lambda fig=None: captured.setdefault("fig", fig)
        try:
            draw()
        finally:
            plt.close = orig
        fig = captured["fig"]
        ax = fig.axes[0]
        lines = {ln.get_label(): ln.get_color() for ln in ax.get_lines()}
        assert lines == colors
        fig.canvas.draw()
        legend, axes = ax.get_legend().get_window_extent(), ax.get_window_extent()
        assert legend.x0 >= axes.x1, "the legend overlaps the axes"
        orig(fig)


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
