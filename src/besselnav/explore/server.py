"""``besselnav explore``'s server: one page and a JSON interface, for the loopback address only.

The standard library's :class:`http.server.ThreadingHTTPServer`, bound to ``127.0.0.1``.  It
serves the page's three files (``static/``, shipped in the package) and four requests:

``GET /api/initial``
    The scene the command was started with, as a scenario file's tables, and the number the
    page's next edit takes.
``POST /api/simulate``
    A scene (JSON) in, the run out (:func:`besselnav.explore.scene.result_json`).  The request's
    ``X-Explore-Edit`` header numbers the page's edits: a request whose number is below the
    newest one seen is answered 409 without computing, and a computation under way stops at its
    next segment when a newer edit arrives (the engine's progress callback asks).
``POST /api/save``
    A scene in, its scenario file (TOML) out.
``POST /api/load``
    A scenario file's text in (its name in ``X-Explore-Filename``), its tables out.

Every scene and file is read by the scenario file's reader, so a bad one is a 400 carrying that
reader's message.  Refused, each with a one-line JSON ``{"error": ...}``: a client not on the
loopback address and a ``Host`` or ``Origin`` that is not this server's (403: another web page,
through DNS rebinding or a cross-site form, must not drive it), a body over
:data:`MAX_BODY_BYTES` (413) or without a length (411), text that is not JSON (400).  A run that
fails (a singular switch, an integrator's failure) is a 422 with the engine's message.
"""

from __future__ import annotations

import ipaddress
import json
import sys
import threading
import time
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources
from typing import Any
from urllib.parse import unquote

from .._validation import ParameterError
from ..scenario import Scenario
from . import scene

#: The largest request body read, bytes: a scene of ten thousand circles is about 0.6 MB.
MAX_BODY_BYTES = 4 * 1024 * 1024
#: The address the server binds: the loopback interface only.
HOST = "127.0.0.1"

_STATIC = {
    "/": ("index.html", "text/html; charset=utf-8"),
    "/index.html": ("index.html", "text/html; charset=utf-8"),
    "/explore.js": ("explore.js", "text/javascript; charset=utf-8"),
    "/explore.css": ("explore.css", "text/css; charset=utf-8"),
}
# The page loads its own files only: no script, style or font from anywhere else. Images from
# data: and blob: URLs are the figures the page draws for download.
_POLICY = (
    "default-src 'self'; script-src 'self'; style-src 'self' 'unsafe-inline'; "
    "img-src 'self' data: blob:; connect-src 'self'; object-src 'none'; base-uri 'none'; "
    "frame-ancestors 'none'"
)


class Refused(Exception):
    """A request answered with an error status and a one-line message."""

    def __init__(self, status: HTTPStatus, message: str) -> None:
        super().__init__(message)
        self.status = status
        self.message = message


class Superseded(Exception):
    """Raised in a run's progress callback when a newer edit has arrived: the run stops."""


class Edits:
    """The newest edit number seen, and the one lock the runs take in turn.

    One run at a time: the machine's cores are better spent on the newest edit than shared
    between edits the page will discard.  A request waiting for the lock checks, once it holds
    it, whether it is still the newest.
    """

    def __init__(self) -> None:
        self.latest = -1
        self._seen = threading.Lock()
        self.running = threading.Lock()

    def arrived(self, edit: int) -> None:
        """Note that edit number ``edit`` has arrived (the newest seen is kept)."""
        with self._seen:
            self.latest = max(self.latest, edit)

    def check(self, edit: int) -> None:
        """Raise :class:`Superseded` when a newer edit than ``edit`` has arrived."""
        if edit < self.latest:
            raise Superseded(f"edit {edit} superseded by edit {self.latest}")


class ExploreServer(ThreadingHTTPServer):
    """The server of one page on ``127.0.0.1:port`` (a free port for 0).

    Parameters
    ----------
    initial : Scenario
        The scene the page starts with.
    port : int
        The TCP port, 0 for a free one (see :attr:`url`).
    log : bool
        Print one line per request on stderr.
    """

    daemon_threads = True
    allow_reuse_address = True

    def __init__(self, initial: Scenario, port: int = 0, log: bool = False) -> None:
        self.initial = initial
        self.edits = Edits()
        self.log = log
        super().__init__((HOST, port), Handler)

    @property
    def port(self) -> int:
        """The TCP port it listens on (the one chosen when it was started with 0)."""
        return int(self.server_address[1])

    @property
    def url(self) -> str:
        """The page's address, ``http://127.0.0.1:PORT/``."""
        return f"http://{HOST}:{self.port}/"

    def allowed_hosts(self) -> set[str]:
        """The ``Host`` values a request may carry: ``127.0.0.1:PORT`` and ``localhost:PORT``."""
        return {f"{HOST}:{self.port}", f"localhost:{self.port}"}

    def handle_error(self, request: Any, client_address: Any) -> None:
        """A connection the page dropped (a newer edit aborts the older request, or the tab
        closed) is let go quietly; anything else is reported as the standard library does."""
        error = sys.exc_info()[1]
        if isinstance(error, (BrokenPipeError, ConnectionResetError)):
            return
        super().handle_error(request, client_address)


def loopback(address: str) -> bool:
    """Whether a client's address is the loopback interface's (``127.0.0.0/8``, ``::1``)."""
    try:
        ip = ipaddress.ip_address(address.split("%", 1)[0])
    except ValueError:
        return False
    mapped = getattr(ip, "ipv4_mapped", None)
    return bool((mapped or ip).is_loopback)


class Handler(BaseHTTPRequestHandler):
    """One request of the page (see the module's docstring for what each path does)."""

    server: ExploreServer
    server_version = "besselnav-explore"
    protocol_version = "HTTP/1.1"

    def log_message(self, format: str, *args: Any) -> None:
        """Print one line per request on stderr, only when the server was started with ``log``."""
        if self.server.log:
            sys.stderr.write(f"besselnav explore: {format % args}\n")

    def do_GET(self) -> None:
        """Answer a GET: the page's files and ``/api/initial`` (the module docstring), refusals
        as JSON."""
        self._answer(self._get)

    def do_POST(self) -> None:
        """Answer a POST: ``/api/simulate``, ``/api/save`` and ``/api/load`` (the module
        docstring), refusals as JSON."""
        self._answer(self._post)

    def _answer(self, handle: Any) -> None:
        try:
            try:
                self._check_client()
                handle()
            except Refused as refused:
                self._send_json(refused.status, {"error": refused.message})
            except (BrokenPipeError, ConnectionResetError):
                raise
            except Exception as error:  # a defect of the server: one line, no traceback
                message = " ".join(f"{type(error).__name__}: {error}".split())
                sys.stderr.write(f"besselnav explore: internal error: {message}\n")
                self._send_json(HTTPStatus.INTERNAL_SERVER_ERROR, {"error": f"internal: {message}"})
        except (BrokenPipeError, ConnectionResetError):
            # The page gave up on the request (a newer edit aborted it): nobody to answer.
            self.close_connection = True

    def _check_client(self) -> None:
        address = str(self.client_address[0])
        if not loopback(address):
            raise Refused(
                HTTPStatus.FORBIDDEN,
                f"client {address} refused: the explorer answers the loopback address only",
            )
        host = self.headers.get("Host")
        if host is not None and host.lower() not in self.server.allowed_hosts():
            raise Refused(
                HTTPStatus.FORBIDDEN,
                f"Host {host!r} refused: the explorer answers {self.server.url} only",
            )
        origin = self.headers.get("Origin")
        if origin is not None and origin.lower().removeprefix("http://") not in (
            self.server.allowed_hosts()
        ):
            raise Refused(
                HTTPStatus.FORBIDDEN,
                f"Origin {origin!r} refused: only the explorer's own page may send requests",
            )

    # GET

    def _get(self) -> None:
        path = self.path.split("?", 1)[0]
        if path == "/api/initial":
            # The page numbers its edits on from the newest one seen (a reloaded page).
            scene_tables = self.server.initial.to_dict()
            next_edit = self.server.edits.latest + 1
            self._send_json(HTTPStatus.OK, {"scene": scene_tables, "next_edit": next_edit})
            return
        if path not in _STATIC:
            raise Refused(HTTPStatus.NOT_FOUND, f"{path}: no such page")
        name, kind = _STATIC[path]
        body = resources.files(__package__).joinpath("static", name).read_bytes()
        self._send(HTTPStatus.OK, body, kind)

    # POST

    def _post(self) -> None:
        path = self.path.split("?", 1)[0]
        handlers = {
            "/api/simulate": self._simulate,
            "/api/save": self._save,
            "/api/load": self._load,
        }
        if path not in handlers:
            raise Refused(HTTPStatus.NOT_FOUND, f"{path}: no such request")
        handlers[path](self._body())

    def _body(self) -> bytes:
        length = self.headers.get("Content-Length")
        if self.headers.get("Transfer-Encoding") is not None or length is None:
            self.close_connection = True
            raise Refused(HTTPStatus.LENGTH_REQUIRED, "a request body needs a Content-Length")
        try:
            size = int(length)
        except ValueError:
            size = -1
        if size < 0:
            self.close_connection = True
            raise Refused(HTTPStatus.BAD_REQUEST, f"Content-Length {length!r} is not a size")
        if size > MAX_BODY_BYTES:
            # Not read: the connection is closed after the answer instead.
            self.close_connection = True
            raise Refused(
                HTTPStatus.REQUEST_ENTITY_TOO_LARGE,
                f"request body of {size} bytes refused: at most {MAX_BODY_BYTES} bytes",
            )
        return self.rfile.read(size)

    def _simulate(self, body: bytes) -> None:
        edit = self._edit()
        scenario = self._scene(body)
        edits = self.server.edits
        edits.arrived(edit)

        def progress(_fraction: float) -> None:
            edits.check(edit)

        with edits.running:
            start = time.perf_counter()
            try:
                edits.check(edit)
                result = scene.run(scenario, progress)
                edits.check(edit)
            except Superseded as superseded:
                raise Refused(HTTPStatus.CONFLICT, str(superseded)) from None
            except ParameterError as error:  # what an engine asks of a scene (engines.check)
                raise Refused(HTTPStatus.BAD_REQUEST, f"{scene.SOURCE}: {error}") from None
            except RuntimeError as error:
                message = " ".join(str(error).split())
                raise Refused(HTTPStatus.UNPROCESSABLE_ENTITY, f"failed: {message}") from None
            seconds = time.perf_counter() - start
        answer = {"edit": edit, "compute_ms": 1e3 * seconds, **scene.result_json(result)}
        self._send_json(HTTPStatus.OK, answer)

    def _save(self, body: bytes) -> None:
        scenario = self._scene(body)
        name = "".join(c if c.isalnum() or c in "-_." else "-" for c in scenario.name)
        self._send(
            HTTPStatus.OK,
            scene.scenario_toml(scenario).encode("utf-8"),
            "application/toml; charset=utf-8",
            {"Content-Disposition": f'attachment; filename="{name or "scene"}.toml"'},
        )

    def _load(self, body: bytes) -> None:
        # The page sends the name percent-encoded: a header holds ASCII only.
        filename = unquote(self.headers.get("X-Explore-Filename", "uploaded.toml"))
        try:
            text = body.decode("utf-8")
        except UnicodeDecodeError as error:
            raise Refused(
                HTTPStatus.BAD_REQUEST,
                f"{filename}: not a text file in UTF-8 (byte {error.start}: {error.reason})",
            ) from None
        try:
            scenario = scene.parse_file(text, filename)
        except scene.SceneError as error:
            raise Refused(HTTPStatus.BAD_REQUEST, str(error)) from None
        self._send_json(HTTPStatus.OK, {"scene": scenario.to_dict()})

    def _scene(self, body: bytes) -> Scenario:
        try:
            return scene.parse_scene(scene.read_json(body))
        except scene.SceneError as error:
            raise Refused(HTTPStatus.BAD_REQUEST, str(error)) from None

    def _edit(self) -> int:
        value = self.headers.get("X-Explore-Edit", "0")
        try:
            edit = int(value)
        except ValueError:
            edit = -1
        if edit < 0:
            raise Refused(
                HTTPStatus.BAD_REQUEST,
                f"X-Explore-Edit: must be an edit's number, an integer >= 0, got {value!r}",
            )
        return edit

    # Sending

    def _send_json(self, status: HTTPStatus, data: Any) -> None:
        body = json.dumps(data, allow_nan=False, separators=(",", ":")).encode("utf-8")
        self._send(status, body, "application/json")

    def _send(
        self,
        status: HTTPStatus,
        body: bytes,
        kind: str,
        extra: dict[str, str] | None = None,
    ) -> None:
        self.send_response(status)
        self.send_header("Content-Type", kind)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.send_header("Content-Security-Policy", _POLICY)
        self.send_header("X-Content-Type-Options", "nosniff")
        for key, value in (extra or {}).items():
            self.send_header(key, value)
        if self.close_connection:
            self.send_header("Connection", "close")
        self.end_headers()
        self.wfile.write(body)
