"""examples/dask_batch.py: a 2-worker LocalCluster plans the same routes bit for bit as
plan_batch in-process (same planned count, same digest), and the printed line keeps its format."""

import importlib.util
import subprocess
import sys

import numpy as np
import pytest

import formation

distributed = pytest.importorskip("dask.distributed", reason="dask[distributed] is not installed (pip install '.[dask]')")


@pytest.fixture(scope="module")
def dask_batch(repo):
    spec = importlib.util.spec_from_file_location("dask_batch", repo / "examples/dask_batch.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


SCEN = "movingai/scen/street/Berlin_0_512.map.scen"
MAP = "movingai/maps/street/Berlin_0_512.map"


def test_local_cluster_matches_plan_batch(shared, dask_batch):
    m, routes = dask_batch.load(str(shared / SCEN), str(shared / MAP), 12)
    assert len(routes) == 12
    for s, g in routes:  # open space: no blocked cell within 2.5 m
        assert m.point_is_free(s[:2], 2.5) and m.point_is_free(g[:2], 2.5)
    f = formation.Formation.preset("wedge", n=3)
    opts = dict(k=8, children="compass")
    starts, goals = dask_batch.arrays(routes)
    local = formation.plan_batch(m, f, starts, goals, **opts)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        with distributed.Client(cluster) as client:
            client.wait_for_workers(2)
            remote, workers = dask_batch.plan_on_dask(client, m, f, routes, opts)
    assert workers == 2
    assert [type(r) for r in remote] == [type(r) for r in local]
    assert sum(isinstance(r, formation.FormationPlan) for r in local) >= 10
    assert formation.batch_digest(remote) == formation.batch_digest(local)


def test_command_line_in_process_and_toml(repo, tmp_path):
    toml = tmp_path / "routes.toml"
    toml.write_text(f'map = "{repo / "examples/maps/corridor_a.yaml"}"\n'
                    "[[route]]\nstart = [1.5, 3.0, 0.0]\ngoal = [10.5, 3.0, 0.0]\n"
                    "[[route]]\nstart = [1.5, 3.0, 0.0]\ngoal = [99.0, 3.0, 0.0]\n")
    r = subprocess.run([sys.executable, str(repo / "examples/dask_batch.py"), str(toml), "--in-process", "--routes", "5"],
                       capture_output=True, text=True, check=True)
    last = r.stdout.strip().splitlines()[-1].split()
    assert last[0] == "dask_batch"
    fields = dict(kv.split("=", 1) for kv in last[1:])
    assert list(fields) == ["routes", "planned", "failed", "workers", "wall_s", "digest"]
    assert (fields["routes"], fields["planned"], fields["failed"], fields["workers"]) == ("2", "1", "1", "1")
    m = formation.load_map(repo / "examples/maps/corridor_a.yaml")
    f = formation.Formation.preset("wedge")
    expected = formation.plan_batch(m, f, np.array([[1.5, 3, 0], [1.5, 3, 0]]), np.array([[10.5, 3, 0], [99, 3, 0]]),
                                    k=8, children="compass")
    assert fields["digest"] == formation.batch_digest(expected)
