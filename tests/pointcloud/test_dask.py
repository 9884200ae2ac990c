"""quatkit.dask on a real two-process dask.distributed cluster: every result equals the
single-machine one bit for bit."""

import os

import numpy as np
import pytest

da = pytest.importorskip("dask.array", reason="dask is the optional 'dask' extra")
distributed = pytest.importorskip("distributed", reason="dask.distributed: 'dask' extra")

import quatkit as qk  # noqa: E402
import quatkit.dask as qd  # noqa: E402
from quatkit import pointcloud as pc  # noqa: E402
from quatkit.cli import main  # noqa: E402

Q = qk.from_euler("xyz", [0.7, -0.3, 2.1])


@pytest.fixture(scope="module")
def client():
    # ":0": a free port for the dashboard; several test processes may start clusters at once
    cluster = distributed.LocalCluster(
        n_workers=2, processes=True, threads_per_worker=1, dashboard_address=":0"
    )
    c = distributed.Client(cluster)
    yield c
    c.close()
    cluster.close()


def points(n=5000, dtype=np.float64, seed=0):
    p = np.random.default_rng(seed).normal(size=(n, 3)) * 100 + 4e5
    p[[3, min(777, n - 1)]] = np.nan
    return p.astype(dtype)


def test_cluster_has_two_worker_processes(client):
    info = client.scheduler_info()["workers"]
    assert len(info) == 2
    pids = client.run(os.getpid)
    assert len(set(pids.values())) == 2 and os.getpid() not in pids.values()


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
@pytest.mark.parametrize("about", ["origin", "centroid", [4e5, 4e5, 4e5]])
def test_transform_points_bit_for_bit(client, dtype, about):
    p = points(dtype=dtype)
    x = da.from_array(p, chunks=(1237, 3))
    got = qd.transform_points(x, Q, about=about, translate=[1, -2, 3]).compute()
    ref = pc.transform_points(p, Q, about=about, translate=[1, -2, 3])
    assert got.dtype == ref.dtype
    np.testing.assert_array_equal(got, ref)


def test_normals_centroid_and_nonfinite_count(client):
    p = points(70000)
    x = da.from_array(p, chunks=(9999, 3))
    np.testing.assert_array_equal(qd.centroid(x), pc.centroid(p))
    np.testing.assert_array_equal(qd.transform_normals(x, Q).compute(), pc.transform_normals(p, Q))
    assert qd.count_nonfinite(x) == 2


def test_columns_split_across_chunks_are_joined(client):
    p = points(100)
    x = da.from_array(p, chunks=(30, 2))
    np.testing.assert_array_equal(qd.transform_points(x, Q).compute(), pc.transform_points(p, Q))


def test_npy_file_on_the_cluster_equals_local(client, tmp_path):
    p = points(20000)
    np.save(tmp_path / "in.npy", p)
    local = pc.rotate_file(tmp_path / "in.npy", tmp_path / "local.npy", Q, about="centroid",
                           translate=[5, 6, 7], chunk_size=3000)  # fmt: skip
    with distributed.get_task_stream(client) as ts:
        remote = pc.rotate_file(tmp_path / "in.npy", tmp_path / "remote.npy", Q,
                                about="centroid", translate=[5, 6, 7], chunk_size=3000,
                                client=client)  # fmt: skip
    assert ts.data and {t["worker"] for t in ts.data} <= set(client.scheduler_info()["workers"])
    a, b = open(tmp_path / "local.npy", "rb").read(), open(tmp_path / "remote.npy", "rb").read()
    assert a == b
    assert (remote.points, remote.nonfinite, remote.pivot) == (20000, 2, local.pivot)
    assert sorted(os.listdir(tmp_path)) == ["in.npy", "local.npy", "remote.npy"]


def test_ply_through_the_cluster_equals_local(client, tmp_path):
    src = pc.sample_path()
    pc.rotate_file(src, tmp_path / "l.ply", Q, about="centroid", chunk_size=300)
    pc.rotate_file(src, tmp_path / "r.ply", Q, about="centroid", chunk_size=300, client=client)
    assert open(tmp_path / "l.ply", "rb").read() == open(tmp_path / "r.ply", "rb").read()


def test_command_line_scheduler(client, tmp_path, capsys):
    np.save(tmp_path / "in.npy", points(3000, np.float32))
    args = ["rotate", str(tmp_path / "in.npy"), "--axis-angle", "1,2,3,40", "--degrees",
            "--about", "centroid", "--chunk-size", "500"]  # fmt: skip
    assert main(args + ["-o", str(tmp_path / "local.npy")]) == 0
    addr = client.scheduler.address
    assert main(args + ["-o", str(tmp_path / "remote.npy"), "--scheduler", addr]) == 0
    out = capsys.readouterr().out.splitlines()
    assert len(out) == 2 and "rotated 3,000 points" in out[1] and "2 with NaN/inf" in out[1]
    a, b = open(tmp_path / "local.npy", "rb").read(), open(tmp_path / "remote.npy", "rb").read()
    assert a == b


def test_unreachable_scheduler_is_a_one_line_error(tmp_path, capsys, monkeypatch):
    import quatkit.pointcloud.cli as rotate_cli

    monkeypatch.setattr(rotate_cli, "CONNECT_TIMEOUT", 1)
    np.save(tmp_path / "in.npy", points(10))
    code = main(["rotate", str(tmp_path / "in.npy"), "-o", str(tmp_path / "o.npy"),
                 "--rotvec", "0,0,1", "--scheduler", "tcp://127.0.0.1:9"])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and "could not connect to the dask scheduler" in err
    assert len(err.strip().splitlines()) == 1


def test_from_npy_is_lazy_and_checks_the_header(tmp_path):
    np.save(tmp_path / "p.npy", points(10))
    x = qd.from_npy(tmp_path / "p.npy", chunk_size=4)
    assert x.chunks == ((4, 4, 2), (3,))
    np.testing.assert_array_equal(x.compute(scheduler="threads"), points(10))
    np.save(tmp_path / "o.npy", np.array([{"a": 1}], dtype=object), allow_pickle=True)
    with pytest.raises(ValueError, match="holds Python objects"):
        qd.from_npy(tmp_path / "o.npy")


def test_input_errors():
    with pytest.raises(ValueError, match=r"Expected `points` to have shape \(n, 3\)"):
        qd.transform_points(da.zeros((4, 2)), Q)
    with pytest.raises(TypeError, match="Expected `points` to hold real numbers"):
        qd.transform_points(da.zeros((4, 3), dtype=complex), Q)
    with pytest.raises(ValueError, match="Expected `about` to be 'origin', 'centroid'"):
        qd.transform_points(da.zeros((4, 3)), Q, about="top")
