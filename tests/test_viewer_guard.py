"""The viewer's edge without a browser: access token, Host and Origin, ports, client input, safe saving."""

from __future__ import annotations

import asyncio
import http.client
import math
import os
import shutil
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request

import numpy as np
import pytest

from linkage import examples, load_bike
from linkage.errors import LinkageError

pytest.importorskip("viser")

from linkage.viewer import guard
from linkage.viewer.app import ViewerApp
from viewing import drag
from linkage.viewer.guard import AccessGate, PortError, check_port


def status_of(url, headers=None):
    req = urllib.request.Request(url, headers=headers or {})
    try:
        with urllib.request.urlopen(req, timeout=10) as resp:
            return resp.status
    except urllib.error.HTTPError as exc:
        return exc.code


# ------------------------------------------------------------------ the token
def test_the_page_needs_the_token_of_the_printed_url(app):
    assert app.url.startswith(f"http://127.0.0.1:{app.port}/") and app.url.endswith(f"/{app.gate.token}/")
    assert len(app.gate.token) >= 32
    assert status_of(app.url) == 200
    root = f"http://127.0.0.1:{app.port}/"
    assert status_of(root) == 403
    assert status_of(root + "index.html") == 403
    token = app.gate.token
    assert status_of(root + token[:-1] + ("A" if token[-1] != "A" else "B") + "/") == 403
    other = ViewerApp(load_bike(app.state.bike.source), port=0)
    try:
        assert other.gate.token != app.gate.token  # random per server
    finally:
        other.stop()


def _ws(url, **kwargs):
    import viser
    from websockets.sync.client import connect

    return connect(url, subprotocols=[f"viser-v{viser.__version__}"], open_timeout=10, **kwargs)


def test_a_websocket_needs_the_token_and_the_viewers_own_origin(app):
    from websockets.exceptions import InvalidStatus

    base = f"ws://127.0.0.1:{app.port}"
    for url, kwargs in ((base + "/", {}), (base + "/wrong", {}),
                        (base + f"/{app.gate.token}", {"origin": "http://evil.example"}),
                        (base + f"/{app.gate.token}", {"origin": "http://127.0.0.1:1"}),
                        (base + f"/{app.gate.token}", {"origin": "null"})):
        with pytest.raises(InvalidStatus) as exc:
            _ws(url, **kwargs)
        assert exc.value.response.status_code == 403, url
    assert app.server.get_clients() == {}
    # with the token, from the viewer's own origin (or from a script, with none): a client
    for kwargs in ({"origin": f"http://127.0.0.1:{app.port}"}, {}):
        with _ws(base + f"/{app.gate.token}", **kwargs) as ws:
            assert ws.subprotocol.startswith("viser-v")
            ws.recv(timeout=10)  # the scene arrives


def test_a_foreign_host_name_is_refused_on_loopback(app):
    """DNS rebinding: a page on evil.example resolved to 127.0.0.1 sends ``Host: evil.example``."""
    conn = http.client.HTTPConnection("127.0.0.1", app.port, timeout=10)
    conn.request("GET", f"/{app.gate.token}/", headers={"Host": f"evil.example:{app.port}"})
    assert conn.getresponse().status == 403
    conn = http.client.HTTPConnection("127.0.0.1", app.port, timeout=10)
    conn.request("GET", f"/{app.gate.token}/", headers={"Host": f"localhost:{app.port}"})
    assert conn.getresponse().status == 200


def test_gate_rules():
    gate = AccessGate("127.0.0.1", 8080, token="t" * 32)
    ok = {"Host": "127.0.0.1:8080"}
    assert gate.refusal("/" + "t" * 32, ok) is None
    assert gate.refusal("/" + "t" * 32 + "/index.html?x=1", {**ok, "Origin": "http://127.0.0.1:8080"}) is None
    assert "token" in gate.refusal("/", ok)
    assert "token" in gate.refusal("/" + "t" * 31, ok)
    assert "Origin" in gate.refusal("/" + "t" * 32, {**ok, "Origin": "http://localhost:8080"})
    assert "Host" in gate.refusal("/" + "t" * 32, {"Host": "127.0.0.1:9999"})
    assert "Host" in gate.refusal("/" + "t" * 32, {"Host": "10.1.2.3:8080"})
    wide = AccessGate("0.0.0.0", 8080, token="t" * 32)  # any name for the machine, but still its own origin
    assert wide.refusal("/" + "t" * 32, {"Host": "bikes.lan:8080", "Origin": "http://bikes.lan:8080"}) is None
    assert "Origin" in wide.refusal("/" + "t" * 32, {"Host": "bikes.lan:8080", "Origin": "http://evil.example"})
    assert guard.is_loopback("127.0.0.2") and guard.is_loopback("::1") and guard.is_loopback("localhost")
    assert not guard.is_loopback("0.0.0.0") and not guard.is_loopback("192.168.1.2")


def test_non_loopback_host_prints_a_warning_and_read_only_saves_nothing(horst_file):
    proc = subprocess.Popen([sys.executable, "-m", "linkage", "view", str(horst_file), "--port", "0",
                             "--host", "0.0.0.0", "--read-only"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        assert "http://0.0.0.0:" in line
        proc.terminate()
        _, err = proc.communicate(timeout=20)
    finally:
        proc.kill()
    assert "warning: --host 0.0.0.0 is reachable from other machines" in err
    viewer = ViewerApp(load_bike(horst_file), port=0, read_only=True)
    try:
        text = horst_file.read_text()
        drag(viewer, "rear_axle", (-441.0, 27.0))
        assert viewer.save_button is None and viewer.save_as_button is None
        with pytest.raises(LinkageError, match="read-only"):
            viewer.state.save()
        with pytest.raises(LinkageError, match="read-only"):
            viewer.state.save("copy.toml")
        assert horst_file.read_text() == text and not (horst_file.parent / "copy.toml").exists()
    finally:
        viewer.stop()


# ------------------------------------------------------------------- ports
def test_a_busy_port_is_an_error_at_once(horst_file):
    bike = load_bike(horst_file)
    for port in (None, 65535):
        with socket.socket() as busy:
            busy.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            try:
                busy.bind(("127.0.0.1", port or 0))
            except OSError:
                pytest.skip(f"port {port} is not free on this machine")
            busy.listen()
            taken = busy.getsockname()[1]
            t0 = time.perf_counter()
            with pytest.raises(PortError, match=f"port {taken} on 127.0.0.1 is busy"):
                ViewerApp(bike, port=taken)
            assert time.perf_counter() - t0 < 1.0
            # the CLI: one line, exit 2, within a second of start-up
            t0 = time.perf_counter()
            out = subprocess.run([sys.executable, "-m", "linkage", "view", str(horst_file), "--port", str(taken)],
                                 capture_output=True, text=True, timeout=60)
            assert out.returncode == 2
            assert out.stderr.startswith("linkage: error: ") and out.stderr.count("\n") == 1
            assert "busy" in out.stderr
            assert time.perf_counter() - t0 < 20


def test_viser_falling_through_to_the_next_port_is_refused(horst_file, monkeypatch):
    """The port is taken between the check and viser's bind (a race): still an error, no other port served."""
    monkeypatch.setattr(guard, "check_port", lambda host, port: None)
    import linkage.viewer.app as app_module  # noqa: F401  (ViewerApp imports check_port at call time)

    bike = load_bike(horst_file)
    for want in (None, 65535):
        with socket.socket() as busy:
            try:
                busy.bind(("127.0.0.1", want or 0))
            except OSError:
                pytest.skip(f"port {want} is not free on this machine")
            busy.listen()
            taken = busy.getsockname()[1]
            t0 = time.perf_counter()
            with pytest.raises(PortError, match="busy"):
                ViewerApp(bike, port=taken)
            assert time.perf_counter() - t0 < 1.0
            # and nothing is left listening on the next port
            with socket.socket() as probe:
                assert probe.connect_ex(("127.0.0.1", (taken + 1) % 65536)) != 0 or taken == 65535


def test_port_zero_asks_for_any_free_port_and_bad_ports_are_errors():
    check_port("127.0.0.1", 0)
    with pytest.raises(PortError, match="0..65535"):
        check_port("127.0.0.1", 70000)
    with pytest.raises(PortError):
        check_port("192.0.2.1", 8080)  # an address this machine does not have


# ------------------------------------------------------------- client input
def _dispatch(app, client_id, message):
    """Hand ``message`` to the server exactly as its websocket handler does for a client."""
    ws = app.server._websock_server
    fut = asyncio.run_coroutine_threadsafe(ws._handle_incoming_message(client_id, message),
                                           ws._background_event_loop)
    fut.result(timeout=10)
    time.sleep(0.3)  # callbacks run on viser's thread pool


def test_a_non_finite_or_out_of_range_value_never_reaches_the_shared_state(app):
    from viser import _messages

    before = (app.state.stroke, app.state.sag, app.state.bike, app.stroke_slider.value, app.state.revision)
    refused = []
    app.input_gate.on_refused = lambda cid, reason: refused.append((cid, reason))
    for value in (math.nan, math.inf, -1.0, 1e9, "3", None, True):
        _dispatch(app, 7, _messages.GuiUpdateMessage(app.stroke_slider._impl.uuid, {"value": value}))
    _dispatch(app, 7, _messages.GuiUpdateMessage(app.sag_slider._impl.uuid, {"value": math.nan}))
    _dispatch(app, 7, _messages.GuiUpdateMessage(app.gear_dropdown._impl.uuid, {"value": "99x1"}))
    _dispatch(app, 7, _messages.GuiUpdateMessage(app.save_as_path._impl.uuid, {"value": "a\x00.toml"}))
    _dispatch(app, 7, _messages.GuiUpdateMessage(app.save_button._impl.uuid, {"disabled": False}))
    for pos in ((math.nan, 0.0, 0.0), (1e6, 0.0, 0.0)):
        _dispatch(app, 7, _messages.TransformControlsUpdateMessage("rear_axle", (1.0, 0.0, 0.0, 0.0), pos))
    assert len(refused) == 13 and {cid for cid, _ in refused} == {7}, "\n".join(r for _, r in refused)
    assert (app.state.stroke, app.state.sag, app.state.bike, app.stroke_slider.value, app.state.revision) == before
    assert app.state.error is None  # nothing was shown to the other tabs
    assert np.all(np.isfinite(app.scene.controls["rear_axle"].position))
    # nothing is wedged: the next good value is taken
    app.stroke_slider.value = 20.0
    time.sleep(0.3)
    assert app.state.stroke == pytest.approx(20.0)
    drag(app, "rear_axle", app.state.bike.point("rear_axle") + [0.0, 1.0])
    assert app.state.error is None


def test_state_refuses_non_finite_settings(app):
    from linkage.errors import UsageError

    for call in (lambda: app.state.set_stroke(math.nan), lambda: app.state.set_sag(math.nan),
                 lambda: app.state.set_sag(math.inf)):
        with pytest.raises(UsageError):
            call()
    assert math.isfinite(app.state.stroke) and math.isfinite(app.state.sag)


def test_a_failing_torque_map_does_not_stop_the_other_updates(app, monkeypatch):
    def broken(point, **kw):
        raise LinkageError(f"point {point!r}: no torque map here")

    monkeypatch.setattr(app.state, "torque_map", broken)
    app.torque_box.value = True
    lr = np.array(app.plots[0].data[1])
    drag(app, "rocker_pivot", app.state.bike.point("rocker_pivot") + [0.0, 10.0])
    assert not np.allclose(np.array(app.plots[0].data[1]), lr)  # the plots moved on
    assert "Moved: rocker_pivot" in app.status.content
    assert "No heatmap" in app.torque_readout.content
    assert str(app.state.analysis.summary["wheel_travel"])[:3] in app.readout.content.replace(" ", "")


# ------------------------------------------------------------------ saving
def test_save_as_writes_only_toml_files_under_the_save_folder(app, horst_file, tmp_path):
    drag(app, "rear_axle", (-441.0, 27.0))
    folder = horst_file.parent
    outside = tmp_path.parent / f"{tmp_path.name}-outside"
    outside.mkdir()
    (outside / "victim.toml").write_text("keep = 1\n")
    (folder / "sub").mkdir()
    os.symlink(outside / "victim.toml", folder / "link.toml")
    os.symlink(outside, folder / "linkdir")
    os.symlink("/dev/null", folder / "null.toml")
    (folder / "adir.toml").mkdir()
    bashrc = folder / ".bashrc"
    bashrc.write_text("echo hi\n")
    refused = {"copy.txt": ".toml", ".bashrc": ".toml", "../x.toml": "..", "sub/../../x.toml": "..",
               "a\x00b.toml": "NUL", "link.toml": "symlink out", "linkdir/x.toml": "outside",
               str(outside / "x.toml"): "outside", "/etc/x.toml": "outside", "null.toml": "symlink out",
               "adir.toml": "regular file", "nosuch/x.toml": "no such folder", "  ": "type a file name"}
    for name, why in refused.items():
        assert app.save(name) is None, name
        assert why in app.status.content, (name, app.status.content)
    assert (outside / "victim.toml").read_text() == "keep = 1\n" and bashrc.read_text() == "echo hi\n"
    assert sorted(p.name for p in outside.iterdir()) == ["victim.toml"]
    # accepted: a plain name and a sub-folder, shown as the absolute path the server resolved
    app.save_as_path.value = "sub/mine.toml"
    assert app.show_save_as_target() == folder.resolve() / "sub" / "mine.toml"
    assert str(folder.resolve() / "sub" / "mine.toml") in app.save_as_where.content
    assert app.save("sub/mine.toml") == folder.resolve() / "sub" / "mine.toml"
    assert f"Saved `{folder.resolve() / 'sub' / 'mine.toml'}`" in app.status.content
    assert load_bike(folder / "sub" / "mine.toml").point("rear_axle").tolist() == [-441.0, 27.0]


def test_save_as_folder_option(horst_file, tmp_path):
    target = tmp_path / "designs"
    target.mkdir()
    viewer = ViewerApp(load_bike(horst_file), port=0, save_dir=target)
    try:
        assert viewer.save("a.toml") == target.resolve() / "a.toml"
        assert viewer.save(str(horst_file)) is None and "outside" in viewer.status.content
    finally:
        viewer.stop()
    with pytest.raises(LinkageError, match="no such folder"):
        ViewerApp(load_bike(horst_file), port=0, save_dir=tmp_path / "nope")


def test_save_refuses_a_file_changed_on_disk(app, horst_file):
    drag(app, "rear_axle", (-441.0, 27.0))
    other = horst_file.read_text().replace('name = "', 'name = "changed elsewhere: ', 1)
    horst_file.write_text(other)
    assert app.save() is None
    assert "changed on disk" in app.status.content and "Save as" in app.status.content
    assert horst_file.read_text() == other  # the other program's edit survives
    # an explicit choice: Save as a new file (Save then writes that one) ...
    assert app.save("mine.toml") is not None and app.state.save_path.name == "mine.toml"
    assert horst_file.read_text() == other
    # ... or Reload, which takes the file as it now is
    app.state.save_path = horst_file
    assert app.reload()
    assert app.state.bike.name.startswith("changed elsewhere") and app.state.moved_points == []
    drag(app, "rear_axle", (-441.0, 27.0))
    assert app.save() == horst_file
    assert load_bike(horst_file).point("rear_axle").tolist() == [-441.0, 27.0]


def test_a_file_that_disappeared_can_still_be_saved(app, horst_file):
    drag(app, "rear_axle", (-441.0, 27.0))
    horst_file.unlink()
    assert app.save("rescued.toml") == horst_file.parent.resolve() / "rescued.toml"
    assert load_bike(horst_file.parent / "rescued.toml").point("rear_axle").tolist() == [-441.0, 27.0]
    # Save after Save as writes the copy; the vanished file can be written anew too
    app.state.save_path = horst_file
    assert app.save() == horst_file and load_bike(horst_file).point("rear_axle").tolist() == [-441.0, 27.0]


@pytest.mark.parametrize("newline,final", [("\r\n", True), ("\n", False), ("\r\n", False)])
def test_line_endings_and_the_final_newline_are_kept(tmp_path, newline, final):
    text = examples.path("horst").read_text().rstrip("\n")
    text = text.replace("\n", newline) + (newline if final else "")
    path = tmp_path / "b.toml"
    path.write_bytes(text.encode())
    viewer = ViewerApp(load_bike(path), port=0)
    try:
        drag(viewer, "rear_axle", (-441.0, 27.0))
        drag(viewer, "shock_rocker", viewer.state.bike.point("shock_rocker") + [2.0, 0.0])  # may add eye_to_eye
        assert viewer.save() == path
    finally:
        viewer.stop()
    new = path.read_bytes().decode()
    assert new.endswith(newline) == final
    if newline == "\r\n":
        assert "\n" not in new.replace("\r\n", "")
    else:
        assert "\r" not in new
    old_lines, new_lines = text.split(newline), new.split(newline)
    changed = [a for a, b in zip(old_lines, new_lines) if a != b]
    assert len(new_lines) - len(old_lines) in (0, 1) and 1 <= len(changed) <= 3


def test_a_symlinked_bike_file_is_saved_through_the_link(tmp_path):
    real = tmp_path / "real.toml"
    shutil.copy(examples.path("horst"), real)
    link = tmp_path / "link.toml"
    os.symlink(real, link)
    viewer = ViewerApp(load_bike(link), port=0)
    try:
        drag(viewer, "rear_axle", (-441.0, 27.0))
        assert viewer.save() == real
    finally:
        viewer.stop()
    assert link.is_symlink() and load_bike(real).point("rear_axle").tolist() == [-441.0, 27.0]


def test_nothing_the_loader_would_refuse_is_written(app, horst_file, monkeypatch):
    import linkage.bikefile

    text = horst_file.read_text()
    drag(app, "rear_axle", (-441.0, 27.0))
    real = linkage.bikefile.load_bike

    def stricter(path):  # a loader that refuses this geometry (as a stricter check would)
        bike = real(path)
        if bike.point("rear_axle")[0] == -441.0:
            raise linkage.errors.BikeFileError(f"{path}: rear_axle is implausible")
        return bike

    monkeypatch.setattr(linkage.bikefile, "load_bike", stricter)
    assert app.save() is None
    assert "loader would refuse it" in app.status.content and str(horst_file) in app.status.content
    assert "linkage-save-" not in app.status.content  # the probe file is not named
    assert horst_file.read_text() == text
    assert [p.name for p in horst_file.parent.iterdir() if p.name.endswith(".tmp")] == []


# ------------------------------------------------------------- the viser seam
def test_the_private_names_of_viser_the_guard_uses_are_there(app):
    """Fails loudly (naming the name) when a viser release moves one: then re-pin viser or update the seam."""
    from linkage.viewer import viser_seam

    viser_seam.check()
    viser_seam.check(app.server)
    assert len(viser_seam.PRIVATE_NAMES) == len(set(viser_seam.PRIVATE_NAMES))


def test_a_moved_private_name_is_a_one_line_error_naming_it(monkeypatch):
    from viser import _messages

    from linkage.errors import UsageError
    from linkage.viewer import viser_seam

    monkeypatch.delattr(_messages, "TransformControlsUpdateMessage")
    with pytest.raises(UsageError, match=r"^viser \S+ has no viser\._messages\.TransformControlsUpdateMessage, which "):
        viser_seam.check()


def test_only_the_seam_reaches_inside_viser():
    from pathlib import Path

    import re

    root = Path(__file__).resolve().parents[1] / "linkage"
    pattern = re.compile(r"_websock|\._impl\b|_gui_input_handle|_handle_from_transform|from viser import _"
                         r"|viser\.infra")
    found = [f"{p.relative_to(root)}:{i}" for p in root.rglob("*.py") if p.name != "viser_seam.py"
             for i, line in enumerate(p.read_text().splitlines(), 1) if pattern.search(line)]
    assert not found, found


def test_serving_leaves_websockets_alone(horst_file):
    """The handshake hook is seen by viser's server module only, and only while the server starts."""
    import websockets.asyncio.server as wss
    import viser.infra._infra as infra

    serve, before = wss.serve, {k: id(v) for k, v in vars(wss).items()}
    viewer = ViewerApp(load_bike(horst_file), port=0)
    try:
        assert viewer.gate.installed
        assert wss.serve is serve and {k: id(v) for k, v in vars(wss).items()} == before
        assert infra.websockets.asyncio.server.serve is serve  # viser's own view is restored too
        assert status_of(f"http://127.0.0.1:{viewer.port}/") == 403  # and the gate still guards
    finally:
        viewer.stop()
