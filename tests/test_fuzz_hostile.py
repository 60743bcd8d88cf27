"""Fuzz: hostile inputs of every failure class give one escaped error line and exit status 2, in seconds.

Classes: deep nesting (bike and region files), special files (a FIFO, a
device, a folder as a photo), huge image headers, markup characters in
names and titles, a closed or full standard output, hostile servers on
127.0.0.1 for ``--dask`` (silent, HTTP, garbage, refused) and malformed
addresses, over-long file names and options, long digit strings, extreme
``[ride]`` values, huge region polygons, control characters in file names,
and the same bounds for the same option in every command.

Bounded: a few examples per generator, everything on loopback; each
in-process run is under the 30 s alarm of :func:`test_fuzz.run_cli`, each
subprocess under a timeout.
"""

from __future__ import annotations

import contextlib
import http.server
import io
import json
import os
import socket
import struct
import subprocess
import sys
import threading
import time
import tracemalloc
import zlib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import bikes
from linkage import examples
from linkage.errors import BikeFileError, UsageError
from linkage.fileio import MAX_NESTING, loads_nested
from test_fuzz import check_outcome, run_cli

HORST = str(examples.path("horst"))
FEW = settings(max_examples=12, deadline=None, derandomize=True,
               suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])


def one_error(status, err, *words):
    """Exit status 2 and exactly one line on stderr, an error naming ``words``."""
    lines = err.splitlines()
    assert status == 2, (status, err)
    assert len(lines) == 1 and lines[0].startswith(("linkage: error: ", "linkage optimize: error: ",
                                                     "linkage analyze: error: ", "linkage pivots: error: ",
                                                     "linkage plot: error: ", "linkage view: error: ")), err
    assert "Traceback" not in err
    for w in words:
        assert w in lines[0], (w, err)
    return lines[0]


def subprocess_cli(*args, stdout=subprocess.PIPE, timeout=60, shell_prefix=None):
    cmd = [sys.executable, "-m", "linkage", *args]
    if shell_prefix is not None:
        cmd = ["sh", "-c", shell_prefix + ' "$@"', "sh", *cmd]
    return subprocess.run(cmd, stdout=stdout, stderr=subprocess.PIPE, text=True, timeout=timeout)


# ---------------------------------------------------------------- deep nesting
@FEW
@given(depth=st.sampled_from([MAX_NESTING + 1, 100, 400, 1200, 5000]),
       kind=st.sampled_from(["array", "table"]), where=st.sampled_from(["bike", "json", "toml"]))
def test_deep_nesting_is_one_error(tmp_path_factory, depth, kind, where):
    folder = tmp_path_factory.mktemp("deep")
    if where == "bike":
        value = "[" * depth + "]" * depth if kind == "array" else "{a = " * depth + "1" + "}" * depth
        path = folder / "bike.toml"
        path.write_text(Path(HORST).read_text() + f"\n[extra]\nx = {value}\n")
        status, _, err = run_cli(["analyze", str(path)])
        one_error(status, err, str(path), "nested")
        return
    if where == "json":
        value = "[" * depth + "]" * depth if kind == "array" else '{"a": ' * depth + "1" + "}" * depth
        path = folder / "region.json"
    else:
        value = "polygon = " + ("[" * depth + "]" * depth if kind == "array" else "{a = " * depth + "1" + "}" * depth)
        path = folder / "region.toml"
    path.write_text(value)
    from linkage.pivots.regions import load_region

    with pytest.raises(UsageError, match="nested more than"):
        load_region(path)


@pytest.mark.parametrize("reader", ["shock_sizes", "custom_loads", "curve"])
@pytest.mark.parametrize("kind", ["deep", "fifo"])
def test_every_other_data_file_reader_is_bounded(tmp_path, reader, kind):
    """The other files a user names (--shock-sizes, a custom load case, a target curve): no hang, no RecursionError."""
    path = tmp_path / ("data.csv" if reader == "curve" else "data.toml")
    if kind == "fifo":
        os.mkfifo(path)
    elif reader == "curve":
        path.write_text("0,1\n" * 10 + "[" * 5000)  # not nested data: a malformed row, named
    else:
        path.write_text("sizes = " + "[" * 5000 + "]" * 5000 + "\n")
    if reader == "shock_sizes":
        from linkage.synthesis.shocks import load_sizes as read
    elif reader == "custom_loads":
        from linkage.statics.api import read_custom as read
    else:
        from linkage.synthesis.targets import read_curve as read
    with _Deadline(10), pytest.raises(UsageError) as info:
        read(str(path))
    assert str(path) in str(info.value)
    if kind == "fifo":
        assert "FIFO" in str(info.value)


def test_nesting_within_the_bound_is_data():
    """The bound refuses only what is deeper than it: MAX_NESTING levels are read as they are."""
    import tomllib

    text = "x = " + "[" * (MAX_NESTING - 1) + "1" + "]" * (MAX_NESTING - 1)
    data = loads_nested(tomllib.loads, text, where="t")
    depth, v = 0, data
    while isinstance(v, (dict, list)):
        v = v["x"] if isinstance(v, dict) else v[0]
        depth += 1
    assert depth == MAX_NESTING and v == 1
    with pytest.raises(BikeFileError, match="t: arrays or tables nested more than"):
        loads_nested(tomllib.loads, "x = [" + text[4:] + "]", where="t", error=BikeFileError)


# ---------------------------------------------------------------- special files
def _png(width: int, height: int) -> bytes:
    """A PNG whose IHDR claims ``width`` x ``height`` (the pixel data is a stub: headers are what is read)."""
    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"\0" * 16)) + chunk(b"IEND", b"")


def _jpeg_claiming(width: int, height: int) -> bytes:
    """A real small JPEG (PIL) with its start-of-frame size rewritten to ``width`` x ``height``."""
    from PIL import Image

    buf = io.BytesIO()
    Image.new("RGB", (8, 8), (200, 10, 10)).save(buf, format="JPEG")
    data = bytearray(buf.getvalue())
    k = 2
    while True:  # walk the segments to the start of frame
        marker, length = data[k + 1], struct.unpack(">H", data[k + 2:k + 4])[0]
        if marker in (0xC0, 0xC1, 0xC2):
            data[k + 5:k + 9] = struct.pack(">HH", height, width)
            return bytes(data)
        k += 2 + length


class _Deadline:
    """Fail (rather than hang) when the block runs longer than ``seconds``."""

    def __init__(self, seconds):
        self.seconds = seconds

    def __enter__(self):
        import signal

        def hang(signum, frame):
            raise AssertionError(f"blocked for more than {self.seconds} s")

        self.old = signal.signal(signal.SIGALRM, hang)
        signal.alarm(self.seconds)
        self.t0 = time.monotonic()
        return self

    def __exit__(self, *exc):
        import signal

        signal.alarm(0)
        signal.signal(signal.SIGALRM, self.old)
        self.elapsed = time.monotonic() - self.t0
        return False


@pytest.mark.parametrize("kind", ["fifo", "folder", "device", "missing"])
def test_a_photo_that_is_not_a_regular_file_is_refused_at_once(tmp_path, kind):
    from linkage.viewer.photo import check_photo, read_photo

    path = {"fifo": tmp_path / "photo.png", "folder": tmp_path, "device": Path("/dev/zero"),
            "missing": tmp_path / "nope.png"}[kind]
    if kind == "fifo":
        os.mkfifo(path)
    for reader in (check_photo, read_photo):
        with _Deadline(10) as d, pytest.raises(UsageError) as info:
            reader(path)
        assert str(path) in str(info.value) and d.elapsed < 3.0
        assert ("FIFO" in str(info.value)) == (kind == "fifo")


def test_view_refuses_a_bad_photo_before_the_server_starts(tmp_path):
    fifo = tmp_path / "pipe.png"
    os.mkfifo(fifo)
    (tmp_path / "huge.png").write_bytes(_png(20000, 10000))
    for photo, words in ((tmp_path / "nope.png", ("no such photo",)), (fifo, ("FIFO",)),
                         (tmp_path / "huge.png", ("20000 x 10000",))):
        t0 = time.monotonic()
        r = subprocess_cli("view", HORST, "--photo", str(photo), "--port", "0", timeout=30)
        assert time.monotonic() - t0 < 20
        one_error(r.returncode, r.stderr, str(photo), *words)
        assert r.stdout == ""  # no URL: the server never started


def test_a_bike_files_photo_table_naming_a_fifo_does_not_hang(tmp_path):
    from linkage.bikefile import load_bike
    from linkage.viewer.photo import photo_from_table

    os.mkfifo(tmp_path / "pipe.jpg")
    path = tmp_path / "bike.toml"
    path.write_text(Path(HORST).read_text() + '\n[photo]\nfile = "pipe.jpg"\n')
    with _Deadline(10), pytest.raises(UsageError, match="FIFO"):
        photo_from_table(load_bike(path))


# ---------------------------------------------------------------- huge headers
@FEW
@given(w=st.integers(1, 2**31 - 1), h=st.integers(1, 2**31 - 1), fmt=st.sampled_from(["png", "jpeg"]))
def test_huge_image_headers_are_refused_from_the_header(tmp_path_factory, w, h, fmt):
    from linkage.viewer.photo import MAX_PIXELS, check_photo, read_photo

    if fmt == "jpeg":  # a JPEG frame holds 16-bit sizes
        w, h = 1 + w % 65535, 1 + h % 65535
    path = tmp_path_factory.mktemp("hdr") / f"photo.{fmt}"
    path.write_bytes(_png(w, h) if fmt == "png" else _jpeg_claiming(w, h))
    if w * h <= MAX_PIXELS:
        assert check_photo(path) == (w, h)  # the size the file was written with
        return
    for reader in (check_photo, read_photo):
        with pytest.raises(UsageError) as info:
            reader(path)
        assert f"{w} x {h} pixels" in str(info.value) and str(path) in str(info.value)


def test_real_photos_report_the_size_they_were_written_with(tmp_path):
    from PIL import Image

    from linkage.viewer.photo import check_photo, read_photo

    for fmt, size in (("PNG", (37, 21)), ("JPEG", (64, 48)), ("JPEG", (5, 300))):
        path = tmp_path / f"p{size[0]}.{fmt.lower()}"
        Image.new("RGB", size, (10, 120, 30)).save(path, format=fmt)
        assert check_photo(path) == size
        assert read_photo(path).pixels.shape == (size[1], size[0], 3)
    (tmp_path / "fake.png").write_bytes(b"GIF89a" + b"\0" * 40)
    with pytest.raises(UsageError, match="not a PNG or JPEG"):
        check_photo(tmp_path / "fake.png")


# ---------------------------------------------------------------- markup characters
_TOKENS = st.lists(st.sampled_from(["\\frac", "\\", "^", "_", "{", "}", "%", "#", "&", "~", "a", " "]),
                   max_size=5).map("".join)
#: Text that matplotlib would parse as (broken) mathtext: markup between two dollar signs.
_MARKUP = st.tuples(_TOKENS, _TOKENS, _TOKENS).map(lambda p: f"{p[0]}${p[1]}^${p[2]}")


@settings(max_examples=3, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(name=_MARKUP, title=_MARKUP)
def test_markup_in_names_and_titles_is_drawn_as_typed(tmp_path_factory, name, title):
    folder = tmp_path_factory.mktemp("markup")
    bike = folder / "bike.toml"
    bike.write_text(bikes.to_toml(bikes.merge(json.loads(json.dumps(_load(HORST))), {"bike": {"name": name}})))
    out = folder / "sheet.png"
    status, _, err = run_cli(["plot", str(bike), "-o", str(out), "--title", title, "--steps", "11"])
    assert status == 0 and "Traceback" not in err, err
    assert out.stat().st_size > 1000


def test_saved_figures_keep_user_text_as_typed(tmp_path):
    """The saved figure's title, legend and suptitle are the strings given (no mathtext); ticks keep theirs."""
    from linkage.plot import off_screen, save_figure

    off_screen()
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    ax.loglog([1, 10, 100], [1, 10, 100], label=r"$\frac$ bike")
    ax.set_title(r"$x^$")
    ax.legend()
    fig.suptitle(r"$a_$ sheet")
    save_figure(ax, tmp_path / "f.png")  # would raise on the markup otherwise
    texts = [ax.title, *ax.get_legend().get_texts(), fig._suptitle]
    assert [t.get_text() for t in texts] == [r"$x^$", r"$\frac$ bike", r"$a_$ sheet"]
    assert all(not t.get_parse_math() for t in texts)
    assert all(t.get_parse_math() for t in ax.get_xticklabels())  # the log axes' own mathtext ticks
    assert (tmp_path / "f.png").stat().st_size > 1000


def _load(path):
    import tomllib

    return tomllib.loads(Path(path).read_text())


# ---------------------------------------------------------------- closed or full stdout
@pytest.mark.parametrize("args", [["analyze", HORST, "--steps", "11"], ["plot", HORST, "-o", "{tmp}/s.png",
                                                                         "--steps", "11"]])
@pytest.mark.parametrize("where", ["full", "closed"])
def test_a_closed_or_full_stdout_is_one_error(tmp_path, args, where):
    args = [a.replace("{tmp}", str(tmp_path)) for a in args]
    if where == "full":
        with open("/dev/full", "w") as full:
            r = subprocess_cli(*args, stdout=full)
    else:
        r = subprocess_cli(*args, shell_prefix="exec 1>&-; exec")
        if args[0] == "plot":  # its output is the image; Python drops print() on a closed stdout
            assert r.returncode == 0 and r.stderr == "" and (tmp_path / "s.png").stat().st_size > 1000
            return
    one_error(r.returncode, r.stderr, "standard output")


def test_a_reader_that_leaves_is_not_an_error():
    r = subprocess.run(f'"{sys.executable}" -m linkage analyze "{HORST}" | head -c 10 > /dev/null; '
                       'echo "${PIPESTATUS[0]}"', shell=True, executable="/bin/bash", capture_output=True,
                       text=True, timeout=60)
    assert "Traceback" not in r.stderr and "Exception ignored" not in r.stderr, r.stderr
    assert r.stdout.strip() == "0"


# ---------------------------------------------------------------- hostile dask servers
@contextlib.contextmanager
def _server(kind):
    """A hostile server on 127.0.0.1: ``silent`` (accepts, says nothing), ``http``, ``garbage`` or ``refused``."""
    if kind == "http":
        httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), http.server.SimpleHTTPRequestHandler)
        worker = threading.Thread(target=httpd.serve_forever, daemon=True)
        worker.start()
        try:
            yield f"tcp://127.0.0.1:{httpd.server_address[1]}"
        finally:
            httpd.shutdown()
            httpd.server_close()
        return
    sock = socket.socket()
    sock.bind(("127.0.0.1", 0))
    port = sock.getsockname()[1]
    if kind == "refused":
        sock.close()  # nothing listens there now
        yield f"127.0.0.1:{port}"
        return
    sock.listen(8)
    held, stop = [], threading.Event()

    def serve():
        sock.settimeout(0.1)
        while not stop.is_set():
            try:
                conn, _ = sock.accept()
            except OSError:
                continue
            held.append(conn)
            if kind == "garbage":
                with contextlib.suppress(OSError):
                    conn.sendall(struct.pack("<Q", 40) + os.urandom(40))

    worker = threading.Thread(target=serve, daemon=True)
    worker.start()
    try:
        yield f"tcp://127.0.0.1:{port}"
    finally:
        stop.set()
        worker.join(2)
        for c in held:
            c.close()
        sock.close()


@pytest.mark.parametrize("kind", ["silent", "http", "garbage", "refused"])
def test_a_dask_address_that_is_no_scheduler_fails_within_3_s(kind):
    with _server(kind) as address:
        t0 = time.monotonic()
        status, _, err = run_cli(["optimize", HORST, "--move", "main_pivot", "--target", "travel=100:200",
                                  "--dask", address])
        elapsed = time.monotonic() - t0
    one_error(status, err, "127.0.0.1")
    assert elapsed < 3.0, (kind, elapsed)
    if kind == "refused":
        assert "refused" in err and elapsed < 1.5


def test_a_real_scheduler_is_identified():
    """The greeting a real dask scheduler sends on a new connection passes the check (the reference: dask)."""
    distributed = pytest.importorskip("dask.distributed")
    from linkage.synthesis.cluster import check_address, identify

    with distributed.LocalCluster(n_workers=0, processes=False, dashboard_address=None, scheduler_port=0,
                                  protocol="tcp://") as cluster:
        t0 = time.monotonic()
        identify(check_address(cluster.scheduler_address))
        assert time.monotonic() - t0 < 1.5


def _family() -> list[int]:
    """This process and every process it started (their process ids)."""
    parents = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as f:
                    parents[int(entry)] = int(f.read().rpartition(")")[2].split()[1])
            except OSError:
                continue
    family = [os.getpid()]
    for pid in family:
        family.extend(child for child, parent in parents.items() if parent == pid)
    return family


def _listening() -> dict[int, str]:
    """The TCP sockets this process and its children listen on: inode -> the local address as the kernel shows it."""
    mine = set()
    for pid in _family():
        try:
            fds = os.listdir(f"/proc/{pid}/fd")
        except OSError:
            continue
        for fd in fds:
            try:
                link = os.readlink(f"/proc/{pid}/fd/{fd}")
            except OSError:
                continue
            if link.startswith("socket:["):
                mine.add(int(link[8:-1]))
    out = {}
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        with open(table) as f:
            for line in f.readlines()[1:]:
                cols = line.split()
                if cols[3] == "0A" and int(cols[9]) in mine:  # LISTEN
                    out[int(cols[9])] = cols[1].rpartition(":")[0]
    return out


@pytest.mark.skipif(not os.path.exists("/proc/net/tcp"), reason="reads the kernel's socket tables (Linux)")
def test_the_local_dask_cluster_listens_only_on_loopback():
    """``--dask local``: every server the cluster opens (scheduler, workers, their HTTP servers) is on 127.0.0.1."""
    pytest.importorskip("dask.distributed")
    from linkage.synthesis import connect

    before = _listening()
    client = connect("local", workers=2)
    try:
        assert client.submit(sum, [1, 2]).result() == 3
        opened = {k: v for k, v in _listening().items() if k not in before}
    finally:
        cluster = client.cluster
        client.close()
        cluster.close()
    assert opened, "the cluster opened no server (the test sees nothing)"
    assert set(opened.values()) <= LOOPBACK, opened


#: 127.0.0.1 and ::1 as the kernel's socket tables write them.
LOOPBACK = {"0100007F", "00000000000000000000000001000000"}


@pytest.mark.skipif(not os.path.exists("/proc/net/tcp"), reason="reads the kernel's socket tables (Linux)")
def test_a_process_cluster_listens_on_loopback_and_its_workers_keep_the_c_heap(monkeypatch):
    """``local_cluster(processes=True)``: the scheduler, the worker processes and their nannies listen on 127.0.0.1
    only, the workers start without dask's 64 KiB heap trim threshold and, where this process's heap is tuned (the
    command line's), tuned as it is, and a sweep on them gives this process's numbers."""
    distributed = pytest.importorskip("dask.distributed")
    from linkage import examples
    from linkage.kinematics import heap
    from linkage.synthesis import sweep
    from linkage.synthesis.cluster import local_cluster

    before = _listening()
    monkeypatch.setattr(heap, "tuned", lambda: True)  # as in the command line (this test process keeps its heap)
    with local_cluster(2, processes=True) as cluster, distributed.Client(cluster) as client:
        opened = {k: v for k, v in _listening().items() if k not in before}
        trims = client.run(lambda: os.environ.get("MALLOC_TRIM_THRESHOLD_"))
        if heap._glibc():
            # (each worker's own module asked: a lambda travels by value, the import runs in the worker)
            asked = client.run(lambda: __import__("linkage.kinematics.heap", fromlist=["tuned"]).tuned())
            assert set(asked.values()) == {True}, asked
        bike = examples.load("horst")
        grid = {"horst_pivot": bike.point("horst_pivot") + np.array([[0.0, 0.0], [4.0, -3.0], [-6.0, 2.0]]),
                "rocker_pivot": bike.point("rocker_pivot") + np.array([[0.0, 0.0], [3.0, 5.0]])}
        far = sweep(bike, list(grid), grid, ["anti_squat@sag", "travel"], client=client)
    assert len(trims) == 2 and set(trims.values()) == {None}, trims
    assert len(opened) >= 4 and set(opened.values()) <= LOOPBACK, opened  # the scheduler and two workers at least
    here = sweep(bike, list(grid), grid, ["anti_squat@sag", "travel"])
    for k in here.values:
        np.testing.assert_array_equal(far.values[k], here.values[k])


@pytest.mark.parametrize("address, words", [
    ("nonsense://x", ["nonsense://"]), ("localhost", ["no port"]), ("::::", ["brackets"]),
    ("127.0.0.1:0", ["port must be 1 to 65535"]), ("127.0.0.1:70000", ["port"]), ("", ["not a scheduler"]),
    ("tcp://[::zz]:8786", ["IPv6"]), ("tls://127.0.0.1:8786", ["tls://"]), ("a b:1", ["not a scheduler"]),
    ("x\n:1", ["x\\n:1"]),
])
def test_malformed_dask_addresses_are_refused_before_connecting(address, words):
    t0 = time.monotonic()
    status, _, err = run_cli(["optimize", HORST, "--move", "main_pivot", "--target", "travel=100:200",
                              "--dask", address])
    one_error(status, err, "--dask", *words)
    assert time.monotonic() - t0 < 3.0


@FEW
@given(text=st.text(alphabet=":/[]ab.0123456789-_ @%\n", max_size=30))
def test_any_dask_address_text_is_an_address_or_a_one_line_refusal(text):
    from linkage.synthesis.cluster import check_address

    try:
        where = check_address(text)
    except UsageError as exc:
        assert "\n" not in str(exc) or "\n" in text  # (escaped at the command line's edge)
        return
    assert 1 <= where.port <= 65535 and where.host
    assert str(where).startswith("tcp://") and str(where).endswith(f":{where.port}")


# ---------------------------------------------------------------- long names, options, digits
@FEW
@given(length=st.integers(256, 4000), nested=st.booleans())
def test_over_long_out_names_are_one_error(tmp_path_factory, length, nested):
    folder = tmp_path_factory.mktemp("long")
    name = "d" * length + "/x.json" if nested else "a" * length + ".json"
    out = str(folder / name)
    status, _, err = run_cli(["analyze", HORST, "--steps", "11", "--out", out])
    line = one_error(status, err)
    assert (f"{length:,} characters" in line if len(out) > 4096 else
            str(folder) in line and ("File name too long" in line or "does not exist" in line))


@FEW
@given(command=st.sampled_from(["plot", "analyze", "pivots", "optimize"]), length=st.integers(4097, 200_000))
def test_over_long_options_are_refused_at_once(command, length):
    option = {"plot": ["-o", "x.png", "--title"], "analyze": ["--gear"], "pivots": ["--move"],
              "optimize": ["--move", "main_pivot", "--target"]}[command]
    t0 = time.monotonic()
    status, _, err = run_cli([command, HORST, *option, "t" * length])
    one_error(status, err, f"{length:,} characters")
    assert time.monotonic() - t0 < 3.0


@FEW
@given(digits=st.integers(7, 4090), where=st.sampled_from(["ring", "cog"]))
def test_long_digit_strings_are_counted_before_int(digits, where):
    gear = f"{'3' * digits}x12" if where == "ring" else f"32x{'1' * digits}"
    status, _, err = run_cli(["analyze", HORST, "--gear", gear])
    one_error(status, err, "CHAINRINGxCOG")
    from linkage.bike import parse_gear

    with pytest.raises(BikeFileError, match="CHAINRINGxCOG"):  # beyond Python's 4300-digit int() limit too
        parse_gear(gear + "1" * 5000)
    assert parse_gear("032x0024") == (32, 24) and parse_gear(" 999999X1 ") == (999999, 1)


@settings(max_examples=6, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(length=st.integers(4097, 300_000), where=st.sampled_from(["name", "point", "photo"]))
def test_over_long_text_in_a_bike_file_is_refused_at_once(tmp_path_factory, length, where):
    """A 200 000-character bike name took minutes to lay out in a plot; any text over 4096 characters is refused."""
    import re

    text = Path(HORST).read_text()
    if where == "name":
        text = re.sub(r'(?m)^name = ".*"$', 'name = "' + "n" * length + '"', text, count=1)
    elif where == "point":
        text = text.replace("[points]\n", "[points]\n" + "p" * length + " = [1.0, 2.0]\n", 1)
    else:
        text += '\n[photo]\nfile = "' + "f" * (length - 4) + '.png"\n'
    path = tmp_path_factory.mktemp("text") / "bike.toml"
    path.write_text(text)
    t0 = time.monotonic()
    status, _, err = run_cli(["plot", str(path), "-o", str(path.with_suffix(".png")), "--steps", "11"])
    one_error(status, err, str(path), f"{length:,} characters")
    assert time.monotonic() - t0 < 3.0


# ---------------------------------------------------------------- [ride] extremes
_RIDE_KEYS = ("rider_mass", "frame_mass", "rear_unsprung_mass", "saddle_stiffness", "saddle_damping",
              "handlebar_damping", "fork_damping", "rear_tyre_stiffness", "rear_tyre_damping",
              "frame_pitch_inertia", "wheel_radius", "rear_damping_ratio")


@settings(max_examples=14, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(key=st.sampled_from(_RIDE_KEYS),
       value=st.sampled_from([1e308, 1e300, 1e30, 1e12, 1e9, 1e6, 0.1, 1e-3, 5e-324, 1e-300]),
       command=st.sampled_from(["ride", "spring"]))
def test_extreme_ride_values_are_refused_or_run(tmp_path_factory, key, value, command):
    path = tmp_path_factory.mktemp("ride") / "bike.toml"
    path.write_text(Path(HORST).read_text() + f"\n[ride]\n{key} = {value!r}\n")
    argv = ([command, str(path), "--duration", "0.3"] if command == "ride"
            else [command, str(path), "--format", "json"])
    status, out, err = run_cli(argv)
    assert check_outcome(status, out, err, argv) is None or status == 0
    if status == 2:
        assert key in err or str(path) in err, err


# ---------------------------------------------------------------- region polygons
def test_a_large_region_polygon_takes_little_memory():
    """5000 vertices: the checks are O(n) in memory (an n x n matrix would be 200 MB)."""
    from linkage.pivots.regions import polygon

    a = np.linspace(0.0, 2 * np.pi, 5000, endpoint=False)
    vertices = np.c_[-400 + 30 * np.cos(a), 300 + 30 * np.sin(a)].tolist()
    tracemalloc.start()
    try:
        region = polygon(vertices)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 40e6, peak
    assert region.area == pytest.approx(0.5 * 5000 * 30 ** 2 * np.sin(2 * np.pi / 5000), rel=1e-9)


def test_region_vertex_counts_are_bounded():
    from linkage.pivots.regions import MAX_VERTICES, polygon

    a = np.linspace(0.0, 2 * np.pi, MAX_VERTICES + 1, endpoint=False)
    with pytest.raises(UsageError, match=f"{MAX_VERTICES + 1:,} vertices; at most {MAX_VERTICES:,}"):
        polygon(np.c_[np.cos(a), np.sin(a)] * 100.0)


@settings(max_examples=40, deadline=None, derandomize=True)
@given(n=st.integers(3, 60), d=st.tuples(st.integers(-9, 9), st.integers(-9, 9)).filter(lambda v: v != (0, 0)),
       origin=st.tuples(st.integers(-500, 500), st.integers(-500, 500)), seed=st.integers(0, 1000),
       bump=st.booleans())
def test_collinear_vertices_have_no_area(n, d, origin, seed, bump):
    """Vertices at integer multiples of one direction (exactly collinear) are refused; moving one off is not."""
    from shapely.geometry import MultiPoint

    from linkage.pivots.regions import polygon

    rng = np.random.default_rng(seed)
    t = np.sort(rng.choice(np.arange(-40, 41), size=n, replace=False)).astype(float)
    pts = np.asarray(origin, float) + t[:, None] * np.asarray(d, float)
    if not bump:
        with pytest.raises(UsageError, match="no area"):
            polygon(pts.tolist())
        return
    tri = [pts[0].tolist(), pts[-1].tolist(), (pts[0] + np.array([-d[1], d[0]], float) * 3).tolist()]
    assert polygon(tri).area == pytest.approx(MultiPoint(tri).convex_hull.area, rel=1e-12)


# ---------------------------------------------------------------- control characters
_CONTROL = st.text(alphabet="ab\n\r\t\x1b\x07\x7f\u2028\u0085", min_size=1, max_size=8).filter(
    lambda s: not s.isprintable())


@FEW
@given(stem=_CONTROL, broken=st.booleans())
def test_control_characters_in_file_names_stay_on_one_line(tmp_path_factory, stem, broken):
    path = tmp_path_factory.mktemp("ctl") / (stem.replace("/", "_") + ".toml")
    if broken:
        path.write_text("[bike\nname = 1\n")
    status, _, err = run_cli(["analyze", str(path)])
    line = one_error(status, err)
    assert line.isprintable()
    from linkage.terminal import one_line

    assert one_line(str(path)) in line


def test_a_bike_name_with_a_newline_stays_on_one_line(tmp_path):
    import re

    path = tmp_path / "bike.toml"  # TOML escapes: the name holds a real newline and an ESC
    path.write_text(re.sub(r'(?m)^name = ".*"$', r'name = "two\\nlines\\u001b[31m"', Path(HORST).read_text(), count=1))
    status, _, err = run_cli(["optimize", str(path), "--move", "main_pivot", "--target", "travel=1:2",
                              "--maxiter", "1", "--popsize", "4", "--steps", "21"])
    line = one_error(status, err, "two\\nlines\\x1b[31m: ")  # the infeasible search names the bike
    assert line.isprintable()


# ---------------------------------------------------------------- same bounds, every command
@pytest.mark.parametrize("option", ["--min-spacing", "--tyre-clearance"])
@pytest.mark.parametrize("value", ["-5", "-1e-9", "1000.5", "1e6"])
def test_the_same_option_has_the_same_bounds_in_every_command(option, value):
    errors = []
    for argv in (["pivots", HORST, option, value], ["optimize", HORST, "--move", "main_pivot",
                                                    "--target", "travel=100:200", option, value]):
        status, _, err = run_cli(argv)
        errors.append(one_error(status, err, option).split("error: ", 1)[1])
    assert errors[0] == errors[1]
