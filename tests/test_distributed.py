"""The model on Dask distributed equals the serial model (docs/distributed.md): a local
cluster of worker processes, a scheduler and workers started as their own processes, and a
worker killed during the run."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import crossview as cv

distributed = pytest.importorskip("distributed")
from distributed import Client, LocalCluster  # noqa: E402

from crossview.database import ModelDatabase  # noqa: E402
from crossview.distributed import fuse_distributed, plane_blocks  # noqa: E402
from crossview.distributed.fusion import fused_views  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
PLANES = "z:0.25:59.75:0.5"


@pytest.fixture(scope="module")
def scans(tmp_path_factory):
    """The seed's three views and three more from other sides, as .npz files."""
    d = tmp_path_factory.mktemp("scans")
    scene = cv.load_scene(ROOT / "examples" / "seed.toml")
    views = scene.scan()
    extra = []
    for k, p in enumerate([[0, -260, 150], [230, 120, -60], [-200, 150, 40]]):
        s0 = scene.sensors[0]
        extra.append(scene.scan_sensor(cv.Sensor(f"extra{k}", s0.device,
                                                 cv.Pose(cv.look_at_rotation(p, [0, 0, 30], [0, 0, 1]), p))))
    paths = []
    for v in views + extra:
        path = d / f"{v.name}.npz"
        v.save(path)
        paths.append(path)
    return paths


@pytest.fixture(scope="module")
def tunnel(tmp_path_factory):
    """A small campaign: 10 stations along 40 m of a curved tunnel, 128 x 512 scans."""
    from crossview.campaign import TunnelDesign, write_tunnel_campaign

    d = tmp_path_factory.mktemp("tunnel")
    write_tunnel_campaign(d, TunnelDesign(length=40.0), stations=10, rows=128, cols=512, seed=3)
    return sorted(d.glob("scan-*.npz")), d / "planes.toml"


def _serial(paths, planes=PLANES):
    model = cv.CrossSectionModel(cv.parse_planes(planes))
    for p in paths:
        for v in cv.scene.load_views([p])[0]:
            model.update(v)
    return model


def _same(a, b):
    sa, sb = a.state(), b.state()
    assert sa.keys() == sb.keys()
    for k in sa:
        assert sa[k].shape == sb[k].shape, k
        assert np.array_equal(sa[k], sb[k]), k


def test_plane_blocks_cover_the_planes_once():
    assert plane_blocks(10, 3) == [(0, 3), (3, 7), (7, 10)]
    assert plane_blocks(2, 5) == [(0, 1), (1, 2)]
    with pytest.raises(cv.InputError, match="blocks"):
        plane_blocks(10, 0)


def test_a_worker_is_sent_only_its_blocks_curves_of_a_scan(tunnel):
    """What crosses to a block's worker is the scan's curves on that worker's planes, every
    one of them: the shares of a partition of the blocks partition the scan's curves."""
    from crossview.distributed.fusion import _prepare, _share

    tunnel_scans, tunnel_planes = tunnel
    planes = cv.parse_planes(tunnel_planes)
    spans = plane_blocks(len(planes), 4)
    (p,) = _prepare(str(tunnel_scans[4]), planes, records=False)
    t = p.table
    shares = [_share([p], spans[k::2])[0] for k in (0, 1)]
    for k, s in enumerate(shares):
        mine = np.zeros(len(t.plane), bool)
        for a, b in spans[k::2]:
            mine |= (t.plane >= a) & (t.plane < b)
        assert 0 < len(s.table.plane) < len(t.plane)
        assert np.array_equal(s.table.plane, t.plane[mine])
        kept = np.concatenate([np.arange(t.offsets[i], t.offsets[i + 1]) for i in np.flatnonzero(mine)])
        assert np.array_equal(s.table.points2d, t.points2d[kept])
        assert np.array_equal(s.table.columns["ranges"], t.columns["ranges"][kept])
        assert (s.name, s.key, s.sensor.tolist(), s.step) == (p.name, p.key, p.sensor.tolist(), p.step)
    assert sum(len(s.table.points2d) for s in shares) == len(t.points2d)


def test_a_local_cluster_of_two_processes_gives_the_serial_model(scans, tunnel):
    """The seed (parallel planes, free-space carving) and the tunnel (guide planes, 360-degree
    scans): bit for bit the serial model, whatever the plane blocks."""
    serial = _serial(scans)
    tunnel_scans, tunnel_planes = tunnel
    serial_tunnel = _serial(tunnel_scans, tunnel_planes)
    assert serial_tunnel.closed_planes == len(serial_tunnel)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as lc, \
            Client(lc) as client:
        for blocks in (1, 7):
            _same(serial, fuse_distributed(scans, cv.parse_planes(PLANES), client, blocks=blocks))
        _same(serial_tunnel, fuse_distributed(tunnel_scans, cv.parse_planes(tunnel_planes), client))
        # a repeated scan is skipped, as update skips it
        again = list(fused_views(scans[:2] + scans[:1], cv.parse_planes(PLANES), client))
        assert [r["skipped"] for r, _, _ in again] == [False, False, True]
        _same(_serial(scans[:2]), again[-1][2])


def _worker_settings():
    import dask

    return (os.environ.get("CROSSVIEW_THREADS"), dask.config.get("distributed.worker.profile.enabled"),
            dask.config.get("distributed.worker.memory.monitor-interval"))


def test_the_local_cluster_of_a_command_fills_the_cores_without_helper_threads():
    """Workers taking every core run the extraction's helper halves on their own thread, and
    (no dashboard) do not sample their stacks, and check their memory every second; fewer
    workers keep their helper threads."""
    from crossview.distributed.cluster import client_for

    cores = len(os.sched_getaffinity(0))
    with client_for(cores) as client:
        assert set(client.run(_worker_settings).values()) == {("1", False, "1s")}
        # its scheduler hands out the reads as they come (the fusion bounds its read-ahead)
        assert client.run_on_scheduler(lambda dask_scheduler: dask_scheduler.WORKER_SATURATION) == float("inf")
    if cores > 1:
        with client_for(1) as client:
            assert set(client.run(_worker_settings).values()) == {(None, False, "1s")}


def _start(args, **kw):
    return subprocess.Popen([sys.executable, "-m", *args], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True, **kw)


@pytest.fixture()
def scheduler_and_workers(tmp_path):
    """`dask scheduler` and two `dask worker` processes on localhost (stopped after)."""
    sched_file = tmp_path / "scheduler.json"
    procs = [_start(["distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port", "0",
                     "--no-dashboard", "--scheduler-file", str(sched_file)])]
    for _ in range(60):
        if sched_file.is_file() and sched_file.stat().st_size:
            break
        time.sleep(0.5)
    address = json.loads(sched_file.read_text())["address"]
    workers = [_start(["distributed.cli.dask_worker", address, "--nworkers", "1", "--nthreads", "1",
                       "--no-dashboard", "--host", "127.0.0.1"]) for _ in range(2)]
    procs += workers
    try:
        with Client(address, timeout=60) as c:
            c.wait_for_workers(2, timeout=120)
        yield address, workers
    finally:
        for p in procs:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGTERM)
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)


def test_a_scheduler_and_two_worker_processes_survive_a_killed_worker(tunnel, scheduler_and_workers):
    address, workers = scheduler_and_workers
    scans, planes = tunnel
    serial = _serial(scans, planes)
    with Client(address, timeout=60) as client:
        _same(serial, fuse_distributed(scans, cv.parse_planes(planes), client))
        # one worker killed once the first view is fused: Dask reruns what it held on the other
        out = None
        for n, (_, _, model) in enumerate(fused_views(scans, cv.parse_planes(planes), client)):
            if n == 0:
                os.killpg(workers[0].pid, signal.SIGKILL)
            out = model
        assert workers[0].wait(timeout=20) != 0
        _same(serial, out)


def test_cli_model_on_workers_writes_the_serial_database(scans, tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    run = (lambda *a: subprocess.run([sys.executable, "-m", "crossview", *a], capture_output=True, text=True,
                                     env=env, timeout=600))
    serial_db, dist_db = tmp_path / "serial.db", tmp_path / "dist.db"
    r = run("model", *map(str, scans), "--planes", PLANES, "-o", str(serial_db), "--quiet")
    assert r.returncode == 0, r.stderr
    r = run("model", *map(str, scans), "--planes", PLANES, "-o", str(dist_db), "--workers", "2", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["model"]["views"] == len(scans)
    with ModelDatabase.open(serial_db, readonly=True) as a, ModelDatabase.open(dist_db, readonly=True) as b:
        _same(a.model(), b.model())
        assert [h["completeness"] for h in a.history()] == pytest.approx([h["completeness"] for h in b.history()])
    r = run("model", *map(str, scans), "--planes", PLANES, "-o", str(tmp_path / "x.db"), "--workers", "0")
    assert r.returncode != 0 and "--workers" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "x.db").exists()


def test_cli_model_on_workers_refuses_a_damaged_scan_in_one_line_and_leaves_no_model(scans, tmp_path):
    """A damaged file among the scans is found on a worker, mid-run: the command fails with
    one line naming it (no worker traceback before it), and the model it had begun is gone,
    as the serial command (which reads every file first) leaves none."""
    broken = tmp_path / "broken.npz"
    broken.write_bytes(Path(scans[0]).read_bytes()[:3000])
    out = tmp_path / "m.db"
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    for workers in ("--workers", "2"), ():
        r = subprocess.run([sys.executable, "-m", "crossview", "model", str(scans[0]), str(broken), str(scans[1]),
                            "--planes", PLANES, "-o", str(out), "--quiet", *workers],
                           capture_output=True, text=True, env=env, timeout=600)
        assert r.returncode == 2, r.stderr
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and "broken.npz" in lines[0] and "not a readable crossview range image" in lines[0], \
            r.stderr
        assert sorted(q.name for q in tmp_path.iterdir()) == ["broken.npz"]
