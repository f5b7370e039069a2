"""powder's outputs read by the real tools of other people: the Rerun SDK and CLI from PyPI
(the same version as the rerun crate, 0.36.3), plyfile, meshio and VTK's own XML readers.

- `powder replay --save` -> .rrd read back with rerun-sdk (entity paths, frames, points,
  one diagnostic value compared with the MCAP); for a 2-D run, Points2D of (x, y) with the
  static y flip of the 2-D view;
- `powder replay --connect` and `powder simulate --rerun` against a real viewer process
  (`rerun --bind ... --save`, headless), checking that the data arrived;
- `powder simulate --foxglove` -> `rerun mcap convert` -> points from the protobuf
  foxglove.PointCloud channel, without powder's own decoder;
- `powder inspect --frame T --out` as .ply, .vtu, .vtp and .csv, each read by an
  independent reader (plyfile, meshio, VTK, the csv module), and every field of every
  particle (id, phase, position, velocity, speed, density, pressure, phi; t and step where
  the format has them) compared exactly, to the bit, with the same frame decoded here from
  the MCAP by PyPI mcap and numpy (not by powder, nor by its CSV export).

Every test stops what it starts, failed or not (the receivers are fixtures), and
conftest.py fails a test that leaves a process running.
"""

import csv
import json
import os
import signal
import socket
import struct
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

REPO = Path(__file__).resolve().parents[2]
BINARY = Path(os.environ.get("POWDER_BIN", REPO / "target" / "release" / "powder"))
# A small dam break: 5 frames (t = 0, 0.005, ..., 0.02 s) of 576 particles.
SCENE = REPO / "tests" / "data" / "tiny_dam_break.toml"
SIM = ["--quiet"]


def powder(*args, timeout=600):
    proc = subprocess.run([str(BINARY), *map(str, args)], cwd=REPO, capture_output=True,
                          text=True, timeout=timeout)
    assert proc.returncode == 0, f"powder {' '.join(map(str, args))} -> {proc.returncode}: {proc.stderr}"
    return proc


@pytest.fixture(scope="module")
def run_log(tmp_path_factory):
    out = tmp_path_factory.mktemp("rerun") / "dam.mcap"
    powder("simulate", SCENE, "-o", out, "--foxglove", *SIM)
    return out


def mcap_contents(path):
    """Frames (time ns, particle count, raw bytes) and diagnostics from the MCAP itself."""
    frames, diags = [], []
    with open(path, "rb") as f:
        for _schema, channel, msg in make_reader(f).iter_messages():
            if channel.topic == "/particles":
                count = struct.unpack_from("<I", msg.data, 8)[0]
                frames.append((msg.log_time, count, msg.data))
            elif channel.topic == "/diagnostics":
                diags.append(json.loads(msg.data))
    return frames, diags


def read_rrd(path):
    """Every row of the recording at `path` on the sim_time index, via rerun-sdk."""
    import rerun as rr

    with rr.server.Server(host="127.0.0.1", datasets={"run": [str(path)]}) as srv:
        ds = srv.client().get_dataset("run")
        table = ds.reader(index="sim_time").to_arrow_table()
        schema = str(ds.schema())
    return table.to_pylist(), schema


def column(rows, suffix):
    names = {k for r in rows for k in r if k.endswith(suffix)}
    assert len(names) == 1, f"one column ending {suffix!r} expected, found {sorted(names)}"
    return names.pop()


def check_recording(rows, schema, frames, diags):
    for entity in ["/particles", "/boundary", "/diagnostics/kinetic_energy", "/scene", "/legend"]:
        assert f"Entity path: {entity}\n" in schema + "\n", f"{entity} missing from the recording"
    pos = column(rows, "/particles:Points3D:positions")
    with_points = [r for r in rows if r[pos] is not None]
    assert len(with_points) == len(frames)
    # sim_time of each frame row equals the MCAP log time.
    got = sorted(int(r["sim_time"].value) for r in with_points)
    assert got == sorted(t for t, _, _ in frames)
    assert all(len(r[pos]) == frames[0][1] for r in with_points)
    # First particle of the first frame, as powder's layout stores it (x array after ids).
    t0, n, data = frames[0]
    first = min(with_points, key=lambda r: r["sim_time"].value)
    x = struct.unpack_from("<f", bytes(shuffled_plane_value(data, 32 + 4 * n, n, 0)))[0]
    assert first[pos][0][0] == pytest.approx(x, abs=0)
    ke = column(rows, "/diagnostics/kinetic_energy:Scalars:scalars")
    last = max((r for r in rows if r[ke] is not None), key=lambda r: r["sim_time"].value)
    assert last[ke][0] == diags[-1]["kinetic_energy"]


def shuffled_plane_value(data, offset, n, i):
    """Element i of a byte-shuffled 4-byte array of n elements starting at `offset`."""
    return [data[offset + k * n + i] for k in range(4)]


def test_replay_save_reads_back_with_rerun_sdk(run_log, tmp_path):
    frames, diags = mcap_contents(run_log)
    assert len(frames) == 5
    rrd = tmp_path / "dam.rrd"
    out = powder("replay", run_log, "--save", rrd).stdout
    assert "replayed 5 frames" in out
    rows, schema = read_rrd(rrd)
    check_recording(rows, schema, frames, diags)


def test_replay_every_and_window(run_log, tmp_path):
    rrd = tmp_path / "part.rrd"
    powder("replay", run_log, "--save", rrd, "--every", "2", "--from", "0.004", "--to", "0.02")
    rows, _ = read_rrd(rrd)
    pos = column(rows, "/particles:Points3D:positions")
    # Frames at 0.005, 0.01, 0.015, 0.02 s in the window; every 2nd: 0.005 and 0.015.
    got = sorted(r["sim_time"].value for r in rows if r[pos] is not None)
    assert got == [5_000_000, 15_000_000]


# A 2-D tank (domain.dimensions = 2): 200 fluid particles at z = 0, frames at 0, 0.01, 0.02 s.
TANK_2D = """
name = "tank-2d"
[domain]
dimensions = 2
min = [0.0, 0.0]
max = [0.1, 0.1]
[gravity]
vector = [0.0, -9.81]
[[fluid]]
min = [0.0, 0.0]
max = [0.1, 0.05]
[resolution]
spacing = 0.005
[numerics]
artificial_viscosity = 0.1
[output]
end_time = 0.02
frame_every = 0.01
"""


def test_replay_of_a_2d_log_has_points2d_flipped_to_y_up(tmp_path):
    """A 2-D run replays as Points2D of (x, y), as logged, with the static y flip that puts
    y up in Rerun's y-down 2-D view; no Points3D."""
    (tmp_path / "tank.toml").write_text(TANK_2D)
    log = tmp_path / "tank.mcap"
    powder("simulate", tmp_path / "tank.toml", "-o", log, "--backend", "cpu", *SIM)
    frames, _ = mcap_contents(log)
    rrd = tmp_path / "tank.rrd"
    assert "replayed 3 frames" in powder("replay", log, "--save", rrd).stdout
    rows, schema = read_rrd(rrd)
    assert "Points3D" not in schema, schema
    pos = column(rows, "/particles:Points2D:positions")
    with_points = [r for r in rows if r[pos] is not None]
    assert sorted(int(r["sim_time"].value) for r in with_points) == sorted(t for t, _, _ in frames)
    t0, n, data = frames[0]
    first = min(with_points, key=lambda r: r["sim_time"].value)
    assert len(first[pos]) == n
    # The first particle's x and y, as powder's layout stores them (x after the ids, then y).
    x, y = (struct.unpack_from("<f", bytes(shuffled_plane_value(data, 32 + 4 * n * k, n, 0)))[0] for k in (1, 2))
    assert first[pos][0] == [x, y]
    for entity in ["/particles", "/boundary"]:
        scale = column(rows, f"{entity}:Transform3D:scale")
        assert {tuple(r[scale][0]) for r in rows if r[scale] is not None} == {(1.0, -1.0, 1.0)}, entity


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def rerun_cli():
    """The `rerun` executable itself. The `rerun` on PATH is a Python wrapper (rerun-sdk's
    rerun_cli, behind a pyenv shim here) that runs this binary as its child: a signal sent to
    the wrapper ends the wrapper and orphans the binary (seen after a CI run: both receivers
    still running, parent 1, still writing the .rrd the test had read). RERUN_CLI_PATH
    overrides it, as it does for the wrapper."""
    if "RERUN_CLI_PATH" in os.environ:
        return os.environ["RERUN_CLI_PATH"]
    import rerun_cli

    path = Path(rerun_cli.__file__).with_name("rerun")
    assert path.is_file(), f"rerun-sdk has no rerun binary at {path}: pip install -r tests/python/requirements.txt"
    return str(path)


class Viewer:
    """`rerun` as a headless gRPC receiver that saves what it gets, in a process group of its
    own so that stopping it reaches everything it started."""

    def __init__(self, save_to):
        self.port = free_port()
        self.save_to = save_to
        self.output = open(save_to.with_suffix(".log"), "w+b")
        self.proc = subprocess.Popen(
            [rerun_cli(), "--bind", "127.0.0.1", "--port", str(self.port), "--save", str(save_to)],
            stdout=self.output, stderr=subprocess.STDOUT, start_new_session=True)
        self.stopped = False

    def wait_listening(self):
        deadline = time.time() + 60
        while time.time() < deadline:
            try:
                socket.create_connection(("127.0.0.1", self.port), timeout=1).close()
                return
            except OSError:
                assert self.proc.poll() is None, f"the rerun receiver exited: {self.said()}"
                time.sleep(0.2)
        raise AssertionError(f"the rerun receiver did not start listening: {self.said()}")

    def said(self):
        self.output.flush()
        self.output.seek(0)
        return self.output.read().decode(errors="replace")[-2000:]

    @property
    def url(self):
        return f"rerun+http://127.0.0.1:{self.port}/proxy"

    def wait_for_recording(self, frames, diags, timeout=60):
        """Waits until the saved .rrd passes check_recording. The receiver writes what it got
        a little after the sender has returned, and no signal makes it flush first (SIGTERM
        and SIGINT both end it at once, 0.36.3: exit -15 / -2, the file as it was), so the
        file is polled; after `timeout` s the last try's failure is the test's."""
        deadline = time.time() + timeout
        while True:
            try:
                rows, schema = read_rrd(self.save_to)
                check_recording(rows, schema, frames, diags)
                return
            except Exception:
                if time.time() > deadline:
                    raise
                time.sleep(0.5)

    def stop(self):
        """SIGTERM to the group, SIGKILL if it has not ended within 60 s. Safe to call twice."""
        if self.stopped:
            return
        self.stopped = True
        try:
            os.killpg(self.proc.pid, signal.SIGTERM)
            self.proc.wait(timeout=60)
        except ProcessLookupError:
            pass
        except subprocess.TimeoutExpired:
            os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait(timeout=60)
            raise AssertionError(f"the rerun receiver ignored SIGTERM for 60 s: {self.said()}")
        finally:
            self.output.close()


@pytest.fixture
def viewer(tmp_path):
    """A receiver saving to tmp_path/recv.rrd, stopped at teardown whatever the test did."""
    v = Viewer(tmp_path / "recv.rrd")
    try:
        v.wait_listening()
        yield v
    finally:
        v.stop()


def test_replay_connect_to_a_real_viewer(run_log, viewer):
    frames, diags = mcap_contents(run_log)
    powder("replay", run_log, "--connect", viewer.url, "--speed", "max")
    viewer.wait_for_recording(frames, diags)


def test_simulate_streams_live_to_a_real_viewer(viewer, tmp_path):
    log = tmp_path / "live.mcap"
    powder("simulate", SCENE, "-o", log, "--rerun", viewer.url, *SIM)
    frames, diags = mcap_contents(log)
    viewer.wait_for_recording(frames, diags)


def test_connect_without_a_viewer_is_one_line(run_log):
    url = f"rerun+http://127.0.0.1:{free_port()}/proxy"
    proc = subprocess.run([str(BINARY), "replay", str(run_log), "--connect", url],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "no Rerun viewer is listening" in proc.stderr


def test_foxglove_point_cloud_opens_in_rerun_without_powder(run_log, tmp_path):
    frames, _ = mcap_contents(run_log)
    rrd = tmp_path / "fox.rrd"
    subprocess.run([rerun_cli(), "mcap", "convert", str(run_log), "-o", str(rrd)], check=True,
                   capture_output=True, timeout=300)
    import rerun as rr

    pos_name = "/foxglove/particles:Points3D:positions"
    with rr.server.Server(host="127.0.0.1", datasets={"fox": [str(rrd)]}) as srv:
        ds = srv.client().get_dataset("fox")
        assert f"Column name: {pos_name}" in str(ds.schema()), str(ds.schema())
        # Rerun's foxglove lens puts the clouds on the `timestamp` timeline (PointCloud.timestamp).
        rows = ds.reader(index="timestamp").to_arrow_table().to_pylist()
    with_points = sorted(((r["timestamp"].value, r[pos_name]) for r in rows if r.get(pos_name)),
                         key=lambda x: x[0])
    assert [t for t, _ in with_points] == [t for t, _, _ in frames]
    assert all(len(p) == frames[0][1] for _, p in with_points)
    # The first point of the first cloud is the first particle of the first powder frame.
    t0, n, data = frames[0]
    x = struct.unpack_from("<f", bytes(shuffled_plane_value(data, 32 + 4 * n, n, 0)))[0]
    assert with_points[0][1][0][0] == x


# The frame the exports below are made from: --frame 0.011 picks the nearest, t = 0.01 s.
EXPORT_AT = 0.011
EXPORT_NS = 10_000_000

# numpy dtypes of the layout document's type names (schemas/particle_frame.json "types").
NUMPY_TYPE = {"u8": "<u1", "u32": "<u4", "u64": "<u8", "f32": "<f4", "f64": "<f8"}


def decode_frame(doc, buf):
    """(header, {field name: numpy array}) of one frame, decoded with numpy from the layout
    document `doc` (the log's own schema record), not by powder: the header fields at their
    offsets, then each planar array, byte-plane shuffled ones gathered back
    (stored[j*n + i] = byte j of element i)."""
    head = {}
    for fld in doc["header"]["fields"]:
        (head[fld["name"]],) = struct.unpack_from("<" + doc["types"][fld["type"]]["struct"], buf, fld["offset"])
    assert head["magic"] == b"PWPF" and head["version"] == 2, head
    n = head[doc["arrays"]["length_field"]]
    off = doc["arrays"]["offset"]
    arrays = {}
    for fld in doc["arrays"]["fields"]:
        k = doc["types"][fld["type"]]["size"]
        raw = np.frombuffer(buf, np.uint8, k * n, off)
        if fld["shuffle"] == "byte_plane":
            raw = raw.reshape(k, n).T
        else:
            assert fld["shuffle"] == "none", fld
        arrays[fld["name"]] = np.ascontiguousarray(raw).view(NUMPY_TYPE[fld["type"]]).reshape(n)
        off += k * n
    assert off == len(buf), f"frame of {n} particles: {len(buf)} bytes, the layout says {off}"
    return head, arrays


@pytest.fixture(scope="module")
def mcap_frame(run_log):
    """The exported frame as the MCAP holds it, read with PyPI mcap (CRCs checked) and
    decoded by decode_frame from the layout JSON in the log's schema record; plus speed,
    which the exports add: |v| summed and rooted in f64, then rounded to f32, as
    powder's Field::Speed does (each square of an f32 is exact in f64, the sum runs
    (vx^2 + vy^2) + vz^2 left to right in both), so it too must match to the bit."""
    with open(run_log, "rb") as f:
        found = [(schema, msg) for schema, _ch, msg in
                 make_reader(f, validate_crcs=True).iter_messages(topics=["/particles"])]
    # The frame nearest EXPORT_AT, as inspect --frame picks it: t = 0.01 s of 0, 0.005, ... 0.02.
    schema, msg = min(found, key=lambda sm: abs(sm[1].log_time - EXPORT_AT * 1e9))
    assert msg.log_time == EXPORT_NS, msg.log_time
    doc = json.loads(schema.data)
    # The schema record is the documented layout (a decoder driven by a different
    # document would not be checking the format the repo promises).
    assert doc == json.loads((REPO / "schemas" / "particle_frame.json").read_text())
    head, a = decode_frame(doc, msg.data)
    assert head["count"] == 576, head  # tests/data/tiny_dam_break.toml
    v64 = [a[k].astype(np.float64) for k in ("vx", "vy", "vz")]
    a["speed"] = np.sqrt(v64[0] * v64[0] + v64[1] * v64[1] + v64[2] * v64[2]).astype(np.float32)
    return head, a


def assert_same(got, want, what):
    """Exact equality, element by element in frame order, to the bit for floats (so -0.0
    != 0.0 and a 1-ulp rounding in an export fails). An array read back in a wider type
    (a reader's choice, not the file's) is first narrowed, and that only if the
    narrowing is lossless, so the comparison is still of the stored values."""
    got, want = np.asarray(got), np.asarray(want)
    assert got.shape == want.shape, f"{what}: shape {got.shape}, the MCAP frame has {want.shape}"
    if got.dtype != want.dtype:
        narrow = got.astype(want.dtype)
        assert np.array_equal(narrow.astype(got.dtype), got), f"{what}: {got.dtype} values that are not {want.dtype}"
        got = narrow
    if want.dtype.kind == "f":
        bits = np.dtype(f"u{want.dtype.itemsize}")
        g, w = got.view(bits), want.view(bits)
    else:
        g, w = got, want
    bad = np.flatnonzero(g != w)
    assert bad.size == 0, (f"{what}: {bad.size} of {want.size} values differ from the MCAP frame; "
                           f"first at {bad[0]}: {got.flat[bad[0]]!r}, MCAP {want.flat[bad[0]]!r}")


# Every format carries all of these (src/inspect/export.rs); each is compared with the MCAP.
FIELDS = ["id", "phase", "x", "y", "z", "vx", "vy", "vz", "speed", "density", "pressure", "phi"]


@pytest.fixture(scope="module")
def exported(run_log, tmp_path_factory):
    d = tmp_path_factory.mktemp("export")
    files = {}
    for ext in ["csv", "ply", "vtp", "vtu"]:
        files[ext] = d / f"frame.{ext}"
        err = powder("inspect", run_log, "--frame", EXPORT_AT, "--out", files[ext]).stderr
        assert "t = 0.01 s" in err, err
    return files


def test_export_csv_matches_the_mcap(mcap_frame, exported):
    """CSV: every column equals the MCAP frame. Rust prints each f32 as the shortest decimal
    that reads back to the same f32, so parsing it (to f64, then rounding to f32) must give
    the stored bits: no tolerance."""
    _, want = mcap_frame
    with open(exported["csv"], newline="") as f:
        reader = csv.reader(f)
        header = next(reader)
        rows = list(reader)
    assert header == FIELDS
    cols = dict(zip(header, zip(*rows)))
    for k in FIELDS:
        if want[k].dtype.kind == "f":
            got = np.array([float(s) for s in cols[k]], dtype=np.float64).astype(np.float32)
        else:
            got = np.array([int(s) for s in cols[k]], dtype=want[k].dtype)
        assert_same(got, want[k], f"csv {k}")


def test_export_ply_matches_the_mcap(mcap_frame, exported):
    """PLY (binary little endian): the same f32 / u32 / u8 bits as the MCAP frame, read by
    plyfile; the header comment carries the frame's t and step exactly."""
    from plyfile import PlyData

    head, want = mcap_frame
    ply = PlyData.read(str(exported["ply"]))
    v = ply["vertex"]
    assert v.count == head["count"]
    assert sorted(p.name for p in v.properties) == sorted(FIELDS)
    for k in FIELDS:
        assert v[k].dtype == want[k].dtype, (k, v[k].dtype)
        assert_same(v[k], want[k], f"ply {k}")
    comment = next(c for c in ply.comments if c.startswith("powder particle frame t = "))
    t, step = comment.removeprefix("powder particle frame t = ").split(" s, step ")
    assert float(t) == head["t"] and int(step.split(",")[0]) == head["step"], (comment, head)


def test_export_vtu_with_meshio_matches_the_mcap(mcap_frame, exported):
    """VTU read by meshio: points, velocity and every scalar equal the MCAP frame (Float32,
    UInt32, UInt8 arrays in the file: exact), one vertex cell per particle in order."""
    import meshio

    head, want = mcap_frame
    n = head["count"]
    m = meshio.read(str(exported["vtu"]))
    assert m.points.shape == (n, 3)
    for c, k in enumerate("xyz"):
        assert_same(m.points[:, c], want[k], f"vtu points {k}")
    vel = np.asarray(m.point_data["velocity"])
    assert vel.shape == (n, 3)
    for c, k in enumerate(["vx", "vy", "vz"]):
        assert_same(vel[:, c], want[k], f"vtu velocity {k}")
    assert sorted(m.point_data) == sorted(["velocity", "speed", "density", "pressure", "phi", "id", "phase"])
    for k in ["speed", "density", "pressure", "phi", "id", "phase"]:
        assert_same(np.asarray(m.point_data[k]).reshape(n), want[k], f"vtu {k}")
    assert [b.type for b in m.cells] == ["vertex"]
    assert_same(m.cells[0].data.reshape(n), np.arange(n, dtype=np.int64), "vtu connectivity")


def test_export_vtp_with_vtk_matches_the_mcap(mcap_frame, exported):
    """VTP read by VTK's own XML reader: points, velocity and every scalar equal the MCAP
    frame exactly; TimeValue is the frame's f64 t exactly (written as the shortest
    round-tripping decimal)."""
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkIOXML import vtkXMLPolyDataReader

    head, want = mcap_frame
    n = head["count"]
    r = vtkXMLPolyDataReader()
    r.SetFileName(str(exported["vtp"]))
    r.Update()
    poly = r.GetOutput()
    assert poly.GetNumberOfPoints() == n
    assert poly.GetNumberOfVerts() == n
    pts = vtk_to_numpy(poly.GetPoints().GetData())
    for c, k in enumerate("xyz"):
        assert_same(pts[:, c], want[k], f"vtp points {k}")
    pd = poly.GetPointData()
    names = sorted(pd.GetArrayName(i) for i in range(pd.GetNumberOfArrays()))
    assert names == sorted(["velocity", "speed", "density", "pressure", "phi", "id", "phase"])
    vel = vtk_to_numpy(pd.GetArray("velocity"))
    for c, k in enumerate(["vx", "vy", "vz"]):
        assert_same(vel[:, c], want[k], f"vtp velocity {k}")
    for k in ["speed", "density", "pressure", "phi", "id", "phase"]:
        assert_same(vtk_to_numpy(pd.GetArray(k)).reshape(n), want[k], f"vtp {k}")
    t = vtk_to_numpy(poly.GetFieldData().GetArray("TimeValue"))
    assert t.tolist() == [head["t"]], (t, head["t"])


def test_replay_shows_the_terrain_as_a_mesh(tmp_path):
    """A run on a DEM: the grid travels in the log and replays as a Mesh3D under the particles."""
    import math

    cs, ncols, nrows = 0.01, 60, 3
    tan = math.tan(math.radians(30))
    row = " ".join(f"{0.3 - tan * (c + 0.5) * cs:.9f}" for c in range(ncols))
    (tmp_path / "slope.asc").write_text(
        f"ncols {ncols}\nnrows {nrows}\nxllcorner 0\nyllcorner 0\ncellsize {cs}\n" + "\n".join([row] * nrows) + "\n")
    text = (REPO / "examples" / "inclined_slide.toml").read_text()
    plane = "[[walls.plane]]\npoint = [0.0, 0.3, 0.0]\nnormal = [0.5, 0.8660254037844386, 0.0]\n"
    assert plane in text
    text = text.replace(plane, "").replace("[resolution]", '[terrain]\nfile = "slope.asc"\n\n[resolution]')
    (tmp_path / "dem.toml").write_text(text)
    log = tmp_path / "dem.mcap"
    powder("simulate", tmp_path / "dem.toml", "-o", log, "--until", "0.01", "--backend", "cpu", *SIM)
    rrd = tmp_path / "dem.rrd"
    powder("replay", log, "--save", rrd)
    rows, schema = read_rrd(rrd)
    assert "Entity path: /terrain\n" in schema + "\n", schema
    col = column(rows, "/terrain:Mesh3D:vertex_positions")
    meshes = [r[col] for r in rows if r[col] is not None]
    assert meshes, "no terrain mesh in the recording"
    vertices = meshes[0]
    assert len(vertices) == ncols * nrows
    # First vertex: the north-west cell's centre, at its elevation.
    assert vertices[0] == pytest.approx([0.5 * cs, 0.3 - tan * 0.5 * cs, 0.5 * cs], abs=1e-6)


def read_asc(path):
    """An ESRI ASCII grid with numpy alone: (header dict, rows north first)."""
    lines = Path(path).read_text().split("\n")
    header = {}
    for line in lines[:6]:
        key, value = line.split()
        header[key.lower()] = float(value)
    return header, np.loadtxt(lines[6:], ndmin=2)


def test_peak_rasters_read_with_numpy_and_keep_the_georeference(tmp_path):
    for name in ["moving_layer.toml", "flat_10x5.asc"]:
        (tmp_path / name).write_bytes((REPO / "tests" / "data" / name).read_bytes())
    log = tmp_path / "layer.mcap"
    powder("simulate", tmp_path / "moving_layer.toml", "-o", log, "--backend", "cpu", *SIM)
    powder("peaks", log)
    dem, heights = read_asc(tmp_path / "flat_10x5.asc")
    for key, want in [("pft", 0.04), ("pfv", 0.5), ("ppr", 250.0)]:
        header, grid = read_asc(tmp_path / f"layer_core_{key}.asc")
        for k in ["ncols", "nrows", "xllcorner", "yllcorner", "cellsize"]:
            assert header[k] == dem[k], (key, k)
        assert grid.shape == heights.shape == (5, 10)
        assert np.allclose(grid, want, rtol=0.05), (key, grid)
