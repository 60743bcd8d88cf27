"""Safe reads and writes: regular files only, symlinks written through, no temporary left behind."""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import bikes
import linkage
import linkage.cli
from linkage import fileio
from linkage.errors import BikeFileError, UsageError

ROOT = Path(__file__).resolve().parents[1]


def _temps(folder):
    return sorted(p.name for p in Path(folder).iterdir() if p.name.endswith(fileio.TEMP_SUFFIX))


# ------------------------------------------------------------------ writing
def test_refuses_a_device_node_and_leaves_it_alone():
    before = os.stat("/dev/null")
    with pytest.raises(UsageError, match=r"^/dev/null: is a character device, not a regular file"):
        fileio.atomic_write_text("/dev/null", "x")
    after = os.stat("/dev/null")
    assert (after.st_ino, after.st_rdev, after.st_mode) == (before.st_ino, before.st_rdev, before.st_mode)


def test_refuses_a_fifo_and_a_folder(tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    with pytest.raises(UsageError, match="is a FIFO"):
        fileio.atomic_write_text(fifo, "x")
    assert fifo.is_fifo()
    with pytest.raises(UsageError, match="is a folder"):
        fileio.atomic_write_text(tmp_path, "x")
    assert _temps(tmp_path) == []


def test_cli_out_onto_a_device_is_one_line(capsys):
    status = linkage.cli.main(["analyze", "--steps", "5", "--out", "/dev/null"])
    err = capsys.readouterr().err
    assert status == 2 and err.count("\n") == 1 and "/dev/null" in err and "character device" in err


@pytest.mark.parametrize("relative", [True, False])
def test_a_symlink_is_written_through_and_stays_a_link(tmp_path, relative):
    real_dir = tmp_path / "real"
    real_dir.mkdir()
    real = real_dir / "bike.toml"
    real.write_text("old\n")
    os.chmod(real, 0o640)
    link = tmp_path / "link.toml"
    link.symlink_to(os.path.relpath(real, tmp_path) if relative else real)
    chain = tmp_path / "chain.toml"
    chain.symlink_to(link)
    fileio.atomic_write_text(chain, "new\n")
    assert chain.is_symlink() and link.is_symlink()
    assert real.read_text() == "new\n" and (real.stat().st_mode & 0o777) == 0o640
    assert _temps(tmp_path) == [] and _temps(real_dir) == []


def test_a_dangling_symlink_creates_its_target(tmp_path):
    link = tmp_path / "link.json"
    link.symlink_to(tmp_path / "target.json")
    fileio.atomic_write_text(link, "{}\n")
    assert link.is_symlink() and (tmp_path / "target.json").read_text() == "{}\n"


def test_a_nul_byte_in_a_name_is_one_error():
    with pytest.raises(UsageError, match="NUL byte"):
        fileio.atomic_write_text("a\x00b.toml", "x")


def test_every_error_removes_the_temporary(tmp_path, monkeypatch):
    target = tmp_path / "out.json"
    target.write_text("precious\n")
    for name in ("fsync", "replace", "chmod"):
        with monkeypatch.context() as mp:
            def boom(*a, **k):
                raise OSError(28, "No space left on device")
            mp.setattr(fileio.os, name, boom)
            with pytest.raises(UsageError, match=f"^{target}: cannot write"):
                fileio.atomic_write_text(target, "new\n")
        assert target.read_text() == "precious\n" and _temps(tmp_path) == []


_SLOW_WRITER = textwrap.dedent("""
    import os, sys, time
    from linkage import fileio
    real = os.fsync
    def slow(fd):
        print("writing", flush=True)
        time.sleep(30)
        real(fd)
    fileio.os.fsync = slow
    fileio.atomic_write_text(sys.argv[1], "new\\n")
""")


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_during_a_write_removes_the_temporary(tmp_path, sig):
    target = tmp_path / "out.json"
    target.write_text("precious\n")
    proc = subprocess.Popen([sys.executable, "-c", _SLOW_WRITER, str(target)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, cwd=ROOT)
    try:
        assert proc.stdout.readline().strip() == "writing"
        assert len(_temps(tmp_path)) == 1  # the write is under way
        proc.send_signal(sig)
        proc.wait(timeout=20)
    finally:
        proc.kill()
    assert proc.returncode != 0
    assert target.read_text() == "precious\n"
    assert _temps(tmp_path) == []


def test_stale_temporaries_of_dead_writers_are_swept_not_live_ones(tmp_path):
    target = tmp_path / "out.json"
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                          text=True).stdout.strip()
    stale = tmp_path / f".out.json.{dead}.abcd1234{fileio.TEMP_SUFFIX}"
    stale.write_text("half")
    live = tmp_path / f".out.json.1.abcd1234{fileio.TEMP_SUFFIX}"  # pid 1 is always alive
    live.write_text("busy")
    other = tmp_path / f".other.json.{dead}.abcd1234{fileio.TEMP_SUFFIX}"
    other.write_text("not this target's")
    fileio.atomic_write_text(target, "{}\n")
    assert not stale.exists() and live.exists() and other.exists()


# ----------------------------------------------------- kill -9 save loop
_LOOP = textwrap.dedent("""
    import json, sys
    from linkage import fileio
    path = sys.argv[1]
    print("started", flush=True)
    k = 0
    while True:
        k += 1
        body = "x" * (200_000 + k % 7)  # big enough that kills land inside a write
        fileio.atomic_write_text(path, json.dumps({"k": k, "body": body, "len": len(body)}) + "\\n")
""")


def _valid(path):
    doc = json.loads(Path(path).read_text())
    assert doc["len"] == len(doc["body"])
    return doc["k"]


def test_kill_9_during_a_save_loop_always_leaves_a_valid_file(tmp_path):
    target = tmp_path / "bike.json"
    fileio.atomic_write_text(target, json.dumps({"k": 0, "body": "", "len": 0}) + "\n")
    rng = random.Random(11)
    strays = 0
    seen = set()
    for _ in range(20):
        proc = subprocess.Popen([sys.executable, "-c", _LOOP, str(target)], stdout=subprocess.PIPE, cwd=ROOT)
        try:
            assert proc.stdout.readline().strip() == b"started"
            time.sleep(rng.uniform(0.0, 0.15))
        finally:
            proc.send_signal(signal.SIGKILL)
            proc.wait(timeout=20)
        seen.add(_valid(target))  # the old file or a new one, whole
        strays += len(_temps(tmp_path))
    # the next write (here: a new writer starting) sweeps what the killed ones left
    fileio.atomic_write_text(target, json.dumps({"k": -1, "body": "", "len": 0}) + "\n")
    assert _valid(target) == -1
    assert _temps(tmp_path) == [], "temporaries of killed writers survive the next write"
    assert len(seen) > 1  # the loop really wrote between kills


# ------------------------------------------------------------------ reading
@pytest.mark.parametrize("path", ["/dev/zero", "/dev/null"])
def test_a_device_as_the_bike_file_is_refused_at_once(path, capsys):
    t0 = time.monotonic()
    assert linkage.cli.main(["analyze", path]) == 2
    err = capsys.readouterr().err
    assert time.monotonic() - t0 < 5
    assert err == f"linkage: error: {path}: is a character device, not a bike file\n"


def test_a_fifo_as_the_bike_file_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "bike.toml"
    os.mkfifo(fifo)
    run = subprocess.run([sys.executable, "-m", "linkage", "analyze", str(fifo)], capture_output=True,
                         text=True, timeout=60, cwd=ROOT)
    assert run.returncode == 2
    assert run.stderr == f"linkage: error: {fifo}: is a FIFO (named pipe), not a bike file\n"


def test_an_oversized_bike_file_is_refused_before_it_is_read(tmp_path, capsys):
    from linkage.validate import MAX_FILE_BYTES

    path = tmp_path / "big.toml"
    text = bikes.to_toml(bikes.data("horst"))
    path.write_text(text + "# " + "x" * (MAX_FILE_BYTES - len(text)) + "\n")
    assert path.stat().st_size > MAX_FILE_BYTES
    assert linkage.cli.main(["analyze", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"linkage: error: {path}: bike file is larger than 1 MiB") and err.count("\n") == 1


@pytest.mark.parametrize("table", ["points", "links"])
def test_too_many_points_or_links_are_refused_before_validation(tmp_path, capsys, table):
    from linkage.validate import MAX_LINKS, MAX_POINTS

    data = bikes.data("horst")
    n = (MAX_POINTS if table == "points" else MAX_LINKS) + 1
    if table == "points":
        data["points"].update({f"p{i}": [float(i), 1.0] for i in range(n)})
    else:
        data["links"] += [{"name": f"l{i}", "points": ["main_pivot", "horst_pivot"]} for i in range(n)]
    path = tmp_path / "many.toml"
    path.write_text(bikes.to_toml(data))
    assert path.stat().st_size < (1 << 20)
    t0 = time.monotonic()
    assert linkage.cli.main(["analyze", str(path)]) == 2
    assert time.monotonic() - t0 < 2.0
    err = capsys.readouterr().err
    assert err.startswith(f"linkage: error: {path}: ") and "more than the 1000" in err and err.count("\n") == 1


def test_read_errors_name_the_file(tmp_path):
    bad = tmp_path / "latin1.toml"
    bad.write_bytes(b"name = \"caf\xe9\"\n")
    with pytest.raises(BikeFileError, match=f"^{bad}: cannot read bike file"):
        linkage.load_bike(bad)
    with pytest.raises(BikeFileError, match=f"^{tmp_path / 'none.toml'}: no such bike file"):
        linkage.load_bike(tmp_path / "none.toml")


# ------------------------------------------------------- line endings
@settings(max_examples=60, deadline=None)
@given(lines=st.lists(st.text(alphabet="ab =[]#1.", max_size=12), min_size=1, max_size=8),
       crlf=st.booleans(), final=st.booleans())
def test_rewrite_keeps_line_endings_and_final_newline(tmp_path_factory, lines, crlf, final):
    nl = "\r\n" if crlf else "\n"
    old = nl.join(lines) + (nl if final else "")
    assume(lines[-1])  # else "no final newline" cannot be told from an empty last line
    new_lines = [line + "x" for line in lines]
    path = tmp_path_factory.mktemp("rw") / "f.toml"
    path.write_bytes(old.encode())
    fileio.rewrite_text(path, "\n".join(new_lines) + "\n")  # an editor's LF text with a final newline
    assert path.read_bytes().decode() == nl.join(new_lines) + (nl if final else "")


def test_rewrite_of_a_new_file_writes_the_text_as_is(tmp_path):
    fileio.rewrite_text(tmp_path / "n.toml", "a\r\nb")
    assert (tmp_path / "n.toml").read_bytes() == b"a\r\nb"
