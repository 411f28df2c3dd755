"""``besselnav explore``'s server: the run it answers for a scene is ``besselnav.simulate`` on the
scenario file it saves for that scene; bad scenes are refused with the scenario file's own
messages; non-loopback clients, foreign hosts and origins, oversized bodies and malformed JSON are
refused; a newer edit stops an older run; Ctrl-C ends the command with exit code 130."""

from __future__ import annotations

import http.client
import json
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import besselnav
from besselnav.explore import MAX_BODY_BYTES, ExploreServer, scene, server
from besselnav.io.scenario_file import ScenarioError, load_scenario

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"


@pytest.fixture
def explorer() -> Iterator[ExploreServer]:
    running = ExploreServer(load_scenario(EXAMPLES / "paper.toml"))
    # A short poll: shutdown() waits for serve_forever to look.
    thread = threading.Thread(target=running.serve_forever, args=(0.02,), daemon=True)
    thread.start()
    yield running
    running.shutdown()
    running.server_close()
    thread.join(timeout=10)


def request(
    explorer: ExploreServer,
    path: str,
    body: bytes | None = None,
    headers: dict[str, str] | None = None,
    method: str | None = None,
) -> tuple[int, dict[str, str], bytes]:
    connection = http.client.HTTPConnection("127.0.0.1", explorer.port, timeout=60)
    try:
        connection.request(method or ("GET" if body is None else "POST"), path, body, headers or {})
        response = connection.getresponse()
        return response.status, dict(response.getheaders()), response.read()
    finally:
        connection.close()


def post_json(
    explorer: ExploreServer, path: str, data: Any, edit: int = 0
) -> tuple[int, dict[str, Any] | str]:
    status, headers, body = request(
        explorer,
        path,
        json.dumps(data).encode(),
        {"Content-Type": "application/json", "X-Explore-Edit": str(edit)},
    )
    if headers["Content-Type"].startswith("application/json"):
        return status, json.loads(body)
    return status, body.decode()


def tables(name: str) -> dict[str, Any]:
    """An example's tables as the page holds them (the scenario's to_dict)."""
    return load_scenario(EXAMPLES / f"{name}.toml").to_dict()


def moved_circle() -> dict[str, Any]:
    """The paper's scene with its circle dragged off the path (no switch)."""
    data = tables("paper")
    data["obstacles"][0].update(x=3.0, y=-1.0, radius=0.35)
    return data


def time_optimal() -> dict[str, Any]:
    """The paper's scene under the panel's timing control, with its limits."""
    data = tables("paper")
    data["controller"]["timing"] = "time-optimal"
    data["robot"]["limits"] = {"max_speed": 2.0, "max_acceleration": 4.0, "max_turn_rate": 3.0}
    return data


SCENES = {
    "paper": lambda: tables("paper"),
    "time-optimal": time_optimal,
    "polygon-and-wall": lambda: tables("polygon-and-wall"),
    "two-circles": lambda: tables("two-circles"),
    "moved circle": moved_circle,
}


@pytest.mark.parametrize("name", list(SCENES))
def test_the_run_answered_is_simulate_on_the_saved_file(
    explorer: ExploreServer, tmp_path: Path, name: str
) -> None:
    data = SCENES[name]()
    status, answer = post_json(explorer, "/api/simulate", data)
    assert status == 200, answer
    assert isinstance(answer, dict)
    status, saved = post_json(explorer, "/api/save", data)
    assert status == 200 and isinstance(saved, str)
    path = tmp_path / "saved.toml"
    path.write_text(saved, encoding="utf-8")
    # The file the page saves, read by the library as any command reads it, and run.
    expected = besselnav.simulate(besselnav.load_scenario(path))
    samples = answer["samples"]
    for key in ("t", "x", "y", "theta", "u1", "u2"):
        np.testing.assert_allclose(samples[key], getattr(expected, key), rtol=0, atol=1e-12)
    clearance = np.array([np.inf if v is None else v for v in samples["clearance"]])
    np.testing.assert_allclose(clearance, expected.clearance, rtol=0, atol=1e-12)
    assert samples["segment"] == expected.segment.tolist()
    assert answer["summary"]["status"] == expected.status
    assert answer["summary"]["switches"] == expected.switches
    events = [[e["t"], e["x"], e["y"], e["theta"]] for e in answer["events"]]
    np.testing.assert_allclose(
        np.reshape(events, (-1, 4)),
        np.reshape([[e.t, e.x, e.y, e.theta] for e in expected.events], (-1, 4)),
        rtol=0,
        atol=1e-12,
    )


def test_the_moved_circle_changes_the_run(explorer: ExploreServer) -> None:
    """The scenes above differ where they must: moving the circle changes switches and path."""
    _, before = post_json(explorer, "/api/simulate", tables("paper"), edit=1)
    _, after = post_json(explorer, "/api/simulate", moved_circle(), edit=2)
    assert isinstance(before, dict) and isinstance(after, dict)
    assert (before["summary"]["switches"], after["summary"]["switches"]) == (1, 0)
    assert before["summary"]["path_length"] != pytest.approx(after["summary"]["path_length"])


def test_a_planned_scene_answers_its_segments(explorer: ExploreServer) -> None:
    """The planned mode's segments come with the run, each with its certified clearance, and
    the path is the library's (a small planned scene: one circle off the line)."""
    data = tables("paper")
    data["controller"].update(avoidance="planned", a=-0.01, terms=4)
    status, answer = post_json(explorer, "/api/simulate", data)
    assert status == 200 and isinstance(answer, dict), answer
    expected = besselnav.simulate(scene.parse_scene(data))
    assert expected.planned is not None
    assert len(answer["planned"]["segments"]) == len(expected.planned["segments"]) >= 1
    np.testing.assert_allclose(answer["samples"]["x"], expected.x, rtol=0, atol=1e-12)
    for segment in answer["planned"]["segments"]:
        clearance = segment["certified_clearance"]
        assert clearance is None or clearance > 0


# Refusals -------------------------------------------------------------------------------------


def _without(data: dict[str, Any], *path: str) -> dict[str, Any]:
    *parents, last = path
    table = data
    for key in parents:
        table = table[key]
    del table[last]
    return data


BAD_SCENES = {
    "negative radius": lambda d: d["obstacles"][0].update(radius=-1.0) or d,
    "misspelled key": lambda d: d["controller"].update(bta=-5.0) or d,
    "text for a number": lambda d: d["robot"].update(x="1.5") or d,
    "start inside a region": lambda d: d["obstacles"][0].update(x=1.5, y=-5.0) or d,
    "no robot": lambda d: _without(d, "robot"),
    "unknown engine": lambda d: d["simulation"].update(engine="fast") or d,
    "positive a": lambda d: d["controller"].update(a=0.5) or d,
    "unknown shape": lambda d: d["obstacles"][0].update(shape="circel") or d,
    "time-optimal without a limit": lambda d: d["controller"].update(timing="time-optimal") or d,
}


@pytest.mark.parametrize("name", list(BAD_SCENES))
def test_a_bad_scene_is_a_400_with_the_scenario_files_message(
    explorer: ExploreServer, tmp_path: Path, name: str
) -> None:
    data = BAD_SCENES[name](tables("paper"))
    status, answer = post_json(explorer, "/api/simulate", data)
    assert status == 400
    assert isinstance(answer, dict)
    # The same tables as a TOML file, read by load_scenario: the same message after the source.
    path = tmp_path / "bad.toml"
    path.write_text(_toml(data), encoding="utf-8")
    with pytest.raises(ScenarioError) as raised:
        load_scenario(path)
    assert answer["error"] == str(raised.value).replace(f"{path}: ", "request: ", 1)
    assert "Traceback" not in answer["error"]
    # Saving is refused alike.
    assert post_json(explorer, "/api/save", data) == (400, answer)


def _toml(data: dict[str, Any]) -> str:
    import tomli_w

    return tomli_w.dumps(data)


def test_an_uploaded_file_is_read_as_a_scenario_file(explorer: ExploreServer) -> None:
    text = (EXAMPLES / "two-circles.toml").read_text()
    status, _, body = request(
        explorer, "/api/load", text.encode(), {"X-Explore-Filename": "two%20circles.toml"}
    )
    assert status == 200
    assert json.loads(body)["scene"] == tables("two-circles") | {"name": "two-circles"}
    broken = text.replace("radius = ", "radius = -", 1)
    status, _, body = request(
        explorer, "/api/load", broken.encode(), {"X-Explore-Filename": "two%20circles.toml"}
    )
    assert status == 400
    message = json.loads(body)["error"]
    assert message.startswith("two circles.toml: obstacles[0].radius: ")
    status, _, body = request(explorer, "/api/load", b"robot = [", {})
    assert status == 400 and "not valid TOML" in json.loads(body)["error"]


@pytest.mark.parametrize(
    ("body", "needle"),
    [
        (b"{not json", "request: not valid JSON: Expecting property name"),
        (b'{"version": NaN}', "request: not valid JSON: NaN is not a number JSON allows"),
        (b"[1, 2]", "request: must be a JSON object holding a scenario file's tables, got list"),
        (b"\xff\xfe", "request: not JSON in UTF-8"),
        (b"[" * 100_000 + b"]" * 100_000, "request: not valid JSON"),
    ],
)
def test_malformed_json_is_a_400(explorer: ExploreServer, body: bytes, needle: str) -> None:
    status, _, answer = request(explorer, "/api/simulate", body, {"X-Explore-Edit": "1"})
    assert status == 400
    assert json.loads(answer)["error"].startswith(needle)


def _raw(explorer: ExploreServer, head: bytes) -> tuple[int, str]:
    """Send ``head`` (request line and headers, no body) and read the answer."""
    with socket.create_connection(("127.0.0.1", explorer.port), timeout=30) as connection:
        connection.sendall(head)
        reply = b""
        while chunk := connection.recv(65536):
            reply += chunk
    status_line, _, rest = reply.partition(b"\r\n")
    return int(status_line.split()[1]), json.loads(rest.partition(b"\r\n\r\n")[2])["error"]


def test_a_body_over_the_limit_is_refused_unread(explorer: ExploreServer) -> None:
    size = MAX_BODY_BYTES + 1
    head = (
        f"POST /api/simulate HTTP/1.1\r\nHost: 127.0.0.1:{explorer.port}\r\n"
        f"Content-Length: {size}\r\nX-Explore-Edit: 1\r\n\r\n"
    ).encode()
    status, message = _raw(explorer, head)
    assert status == 413
    assert message == f"request body of {size} bytes refused: at most {MAX_BODY_BYTES} bytes"
    # A body at the limit is read (and refused for what it is, not for its size).
    status, _, answer = request(explorer, "/api/simulate", b" " * MAX_BODY_BYTES)
    assert status == 400 and "not valid JSON" in json.loads(answer)["error"]


def test_a_body_without_a_length_is_refused(explorer: ExploreServer) -> None:
    head = f"POST /api/simulate HTTP/1.1\r\nHost: 127.0.0.1:{explorer.port}\r\n\r\n".encode()
    assert _raw(explorer, head) == (411, "a request body needs a Content-Length")


@pytest.mark.parametrize("address", ["203.0.113.7", "192.168.1.20", "::ffff:10.0.0.1", "fe80::1"])
def test_a_client_off_the_loopback_address_is_refused(address: str) -> None:
    """The handler as the server runs it, on one end of a socket pair, told the client's address
    is ``address``: refused with a 403 before the request is looked at."""
    running = ExploreServer(load_scenario(EXAMPLES / "paper.toml"))
    ours, theirs = socket.socketpair()
    try:
        theirs.sendall(f"GET /api/initial HTTP/1.1\r\nHost: {running.url[7:-1]}\r\n\r\n".encode())
        theirs.shutdown(socket.SHUT_WR)
        server.Handler(ours, (address, 40000), running)
        ours.close()
        reply = theirs.makefile("rb").read()
    finally:
        theirs.close()
        running.server_close()
    assert reply.startswith(b"HTTP/1.1 403")
    assert json.loads(reply.partition(b"\r\n\r\n")[2])["error"] == (
        f"client {address} refused: the explorer answers the loopback address only"
    )


def test_a_client_gone_before_the_answer_is_no_error(capsys: pytest.CaptureFixture[str]) -> None:
    """The page aborts a request when a newer edit comes (AbortController): the server finds the
    connection closed when it answers, and lets it go, printing nothing."""
    running = ExploreServer(load_scenario(EXAMPLES / "paper.toml"))
    ours, theirs = socket.socketpair()
    try:
        theirs.sendall(f"GET /api/initial HTTP/1.1\r\nHost: {running.url[7:-1]}\r\n\r\n".encode())
        theirs.close()  # gone before the answer
        server.Handler(ours, ("127.0.0.1", 40000), running)
    finally:
        ours.close()
        running.server_close()
    assert capsys.readouterr().err == ""


def test_loopback_addresses() -> None:
    assert server.loopback("127.0.0.1") and server.loopback("127.3.2.1")
    assert server.loopback("::1") and server.loopback("::ffff:127.0.0.1")
    assert not server.loopback("10.0.0.1") and not server.loopback("not an address")


def test_the_server_binds_the_loopback_interface_only(explorer: ExploreServer) -> None:
    assert explorer.server_address[0] == "127.0.0.1"


@pytest.mark.parametrize(
    ("header", "value"),
    [("Host", "evil.example:80"), ("Origin", "http://evil.example"), ("Host", "127.0.0.1:1")],
)
def test_a_foreign_host_or_origin_is_refused(
    explorer: ExploreServer, header: str, value: str
) -> None:
    status, _, body = request(explorer, "/api/initial", headers={header: value})
    assert status == 403
    assert json.loads(body)["error"].startswith(f"{header} {value!r} refused")


def test_unknown_paths_and_bad_edit_numbers(explorer: ExploreServer) -> None:
    assert request(explorer, "/etc/passwd")[0] == 404
    assert request(explorer, "/api/run", b"{}")[0] == 404
    status, _, body = request(explorer, "/api/simulate", b"{}", {"X-Explore-Edit": "-3"})
    assert status == 400 and json.loads(body)["error"].startswith("X-Explore-Edit: must be")


def test_the_page_loads_only_its_own_files(explorer: ExploreServer) -> None:
    status, headers, page = request(explorer, "/")
    assert status == 200
    assert "default-src 'self'" in headers["Content-Security-Policy"]
    text = page.decode()
    assert "http://" not in text.replace('xmlns="http://www.w3.org/2000/svg"', "")
    assert "https://" not in text
    for name in ("explore.js", "explore.css"):
        status, _, body = request(explorer, f"/{name}")
        assert status == 200 and b"https://" not in body


# Edits ----------------------------------------------------------------------------------------


def test_an_older_edit_is_not_computed(explorer: ExploreServer) -> None:
    assert post_json(explorer, "/api/simulate", tables("paper"), edit=5)[0] == 200
    status, answer = post_json(explorer, "/api/simulate", tables("paper"), edit=4)
    assert (status, answer) == (409, {"error": "edit 4 superseded by edit 5"})


def test_a_newer_edit_stops_a_run_under_way(
    explorer: ExploreServer, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A slow run (its engine reports progress and waits) is stopped at its next progress
    report once a newer edit arrives; the newer edit is then computed."""
    started, reports = threading.Event(), []
    real_run = scene.run

    def slow_run(scenario: besselnav.Scenario, progress: Any = None) -> Any:
        if not started.is_set():
            started.set()
            for k in range(3000):  # at most 30 s
                reports.append(k)
                progress(k / 3000)
                time.sleep(0.01)
        return real_run(scenario, progress)

    monkeypatch.setattr(scene, "run", slow_run)
    answers: dict[int, Any] = {}
    older = threading.Thread(
        target=lambda: answers.setdefault(
            1, post_json(explorer, "/api/simulate", tables("paper"), 1)
        )
    )
    older.start()
    assert started.wait(30)
    newer = post_json(explorer, "/api/simulate", moved_circle(), edit=2)
    older.join(60)
    assert answers[1] == (409, {"error": "edit 1 superseded by edit 2"})
    assert len(reports) < 3000
    assert newer[0] == 200


@pytest.mark.parametrize(
    ("example", "engine"),
    [
        ("planned-clutter", "analytic"),
        ("paper", "analytic"),
        ("paper", "ode"),
        ("paper-diffdrive", "sampled"),
    ],
)
def test_the_engine_stops_when_its_progress_callback_raises(example: str, engine: str) -> None:
    """What the server relies on: each engine (and the planned mode) reports progress and lets
    the exception of its progress callback through, at its first report, unfinished."""
    calls = []

    def stop(fraction: float) -> None:
        calls.append(fraction)
        raise server.Superseded("newer edit")

    chosen = load_scenario(EXAMPLES / f"{example}.toml").replace_settings(engine=engine)
    with pytest.raises(server.Superseded):
        scene.run(chosen, stop)
    assert len(calls) == 1 and calls[0] < 1


# The command ----------------------------------------------------------------------------------


def test_the_command_serves_until_ctrl_c_and_exits_130() -> None:
    process = subprocess.Popen(
        [sys.executable, "-m", "besselnav", "explore", "two-circles", "--no-browser"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert process.stdout is not None
        line = process.stdout.readline()
        assert line.startswith("besselnav explore: http://127.0.0.1:"), line
        url = line.split()[2]
        host, port = url[len("http://") :].rstrip("/").split(":")
        connection = http.client.HTTPConnection(host, int(port), timeout=30)
        connection.request("GET", "/api/initial")
        assert json.loads(connection.getresponse().read())["scene"]["name"] == "two-circles"
        connection.close()
        process.send_signal(signal.SIGINT)
        _, stderr = process.communicate(timeout=30)
    finally:
        process.kill()
    assert process.returncode == 130
    assert stderr.strip() == "besselnav: interrupted"


def test_the_command_refuses_a_bad_scenario_before_listening(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("version = 1\n[robot]\nx = 1\ny = 1\n", encoding="utf-8")
    done = subprocess.run(
        [sys.executable, "-m", "besselnav", "explore", str(bad), "--no-browser"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 2
    assert done.stderr == f"besselnav: error: {bad}: robot.theta: missing (required)\n"
    assert done.stdout == ""


@pytest.mark.parametrize("dropped", [ConnectionResetError, BrokenPipeError])
def test_a_dropped_connection_is_let_go_quietly_and_other_errors_are_not(
    explorer: ExploreServer, capsys: pytest.CaptureFixture[str], dropped: type[OSError]
) -> None:
    # As socketserver calls it: inside the except clause of the request's failure.
    try:
        raise dropped(104, "Connection reset by peer")
    except OSError:
        explorer.handle_error(None, ("127.0.0.1", 1))
    assert capsys.readouterr().err == ""
    try:
        raise ValueError("a defect")
    except ValueError:
        explorer.handle_error(None, ("127.0.0.1", 1))
    assert "ValueError: a defect" in capsys.readouterr().err
