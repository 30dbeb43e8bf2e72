"""Local web server of the annotation page (``humanimation annotate``).

Binds 127.0.0.1 only.  It serves exactly the three files of
``web/annotate/`` (a fixed table: no path from a request ever reaches the
file system), the video's frames as JPEG, the tracked points if a tracks
file was given, and takes the annotations through one POST endpoint that
validates them (:func:`humanimation.io.annotations.annotations_from_dict`)
before writing the file atomically.

Routes::

    GET  /                      the page (index.html)
    GET  /annotate.js, /annotate.css
    GET  /api/info              video size, frames, fps, joints, parents, saved annotations, and
                                where the tracks are doubtful (:func:`humanimation.track.review.doubtful_starts`)
    GET  /api/frame/T.jpg       frame T as JPEG
    GET  /api/tracks/T          tracked points of frame T: {"uv": [[u, v] | null] x 16}
    POST /api/annotations       the annotations JSON; 200 {"saved": path} or 400 {"error": msg}
"""

from __future__ import annotations

import json
import re
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import cv2
import numpy as np

from ..errors import InputError
from ..io.annotations import annotations_from_dict, save_annotations
from ..skeleton import JOINT_NAMES, PARENTS
from ..track.review import DOUBT_CONFIDENCE, doubtful_starts

PAGE_DIR = Path(__file__).resolve().parent / "annotate"
#: URL path -> (file in PAGE_DIR, content type).  Nothing else is served from disk.
STATIC = {
    "/": ("index.html", "text/html; charset=utf-8"),
    "/index.html": ("index.html", "text/html; charset=utf-8"),
    "/annotate.js": ("annotate.js", "text/javascript; charset=utf-8"),
    "/annotate.css": ("annotate.css", "text/css; charset=utf-8"),
}
#: Largest POST body accepted, bytes (an annotation of every frame of a long video fits).
MAX_UPLOAD_BYTES = 2_000_000
_FRAME = re.compile(r"^/api/frame/(\d{1,9})\.jpg$")
_TRACKS = re.compile(r"^/api/tracks/(\d{1,9})$")


class AnnotationApp:
    """What the server needs: frames, optional tracks, where to save.

    Parameters
    ----------
    source : a :class:`humanimation.video.FrameSource`
    out_path : where POSTed annotations are written
    tracks : optional :class:`humanimation.io.Tracks` shown as tracked points
    annotations : optional :class:`~humanimation.io.annotations.Annotations` to start from
    """

    def __init__(self, source, out_path, *, tracks=None, annotations=None):
        self.source = source
        self.out_path = Path(out_path)
        self.tracks = tracks
        self.annotations = annotations
        self.doubtful = [] if tracks is None else doubtful_starts(tracks.uv, tracks.confidence)
        self._lock = threading.Lock()
        self.saves = 0

    def info(self) -> dict:
        w, h = self.source.image_size
        return {"image_size": [w, h], "n_frames": self.source.n_frames, "fps": self.source.fps,
                "joint_names": list(JOINT_NAMES), "parents": list(PARENTS),
                "has_tracks": self.tracks is not None,
                "doubtful": self.doubtful, "doubt_confidence": DOUBT_CONFIDENCE,
                "output": str(self.out_path),
                "annotations": None if self.annotations is None else self.annotations.to_dict()}

    def frame_jpeg(self, t: int) -> bytes:
        with self._lock:
            rgb = self.source.frame(t)
        ok, buf = cv2.imencode(".jpg", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, 90])
        if not ok:
            raise InputError(f"frame {t} could not be encoded")
        return buf.tobytes()

    def tracked(self, t: int) -> dict:
        if self.tracks is None or not (0 <= t < self.tracks.n_frames):
            return {"uv": [None] * len(JOINT_NAMES)}
        uv = self.tracks.uv[t]
        return {"uv": [None if not np.all(np.isfinite(p)) else [float(p[0]), float(p[1])] for p in uv]}

    def save(self, obj) -> Path:
        ann = annotations_from_dict(obj, "annotations sent by the page")
        ann.check_fits(self.source.image_size, self.source.n_frames, "annotations sent by the page")
        with self._lock:
            save_annotations(self.out_path, ann)
            self.annotations = ann
            self.saves += 1
        return self.out_path


def _handler(app: AnnotationApp):
    class Handler(BaseHTTPRequestHandler):
        server_version = "humanimation-annotate"

        def log_message(self, format, *args):  # quiet: the terminal shows the URL only
            pass

        def _send(self, status: int, body: bytes, ctype: str) -> None:
            self.send_response(status)
            self.send_header("Content-Type", ctype)
            self.send_header("Content-Length", str(len(body)))
            self.send_header("Cache-Control", "no-store")
            self.send_header("X-Content-Type-Options", "nosniff")
            self.end_headers()
            self.wfile.write(body)

        def _json(self, status: int, obj) -> None:
            self._send(status, json.dumps(obj).encode("utf-8"), "application/json")

        def do_GET(self):
            path = self.path.split("?", 1)[0]
            if path in STATIC:
                name, ctype = STATIC[path]
                self._send(200, (PAGE_DIR / name).read_bytes(), ctype)
                return
            if path == "/api/info":
                self._json(200, app.info())
                return
            m = _FRAME.match(path)
            if m:
                t = int(m.group(1))
                if t >= app.source.n_frames:
                    self._json(404, {"error": f"no frame {t} (the video has {app.source.n_frames})"})
                    return
                try:
                    self._send(200, app.frame_jpeg(t), "image/jpeg")
                except InputError as e:
                    self._json(500, {"error": str(e)})
                return
            m = _TRACKS.match(path)
            if m:
                self._json(200, app.tracked(int(m.group(1))))
                return
            self._json(404, {"error": "not found"})

        def do_POST(self):
            if self.path.split("?", 1)[0] != "/api/annotations":
                self._json(404, {"error": "not found"})
                return
            try:
                length = int(self.headers.get("Content-Length", ""))
            except ValueError:
                self._json(411, {"error": "Content-Length required"})
                return
            if length < 0 or length > MAX_UPLOAD_BYTES:
                self._json(413, {"error": f"upload of {length} bytes refused (limit {MAX_UPLOAD_BYTES})"})
                self.close_connection = True
                return
            raw = self.rfile.read(length)
            try:
                obj = json.loads(raw.decode("utf-8"))
            except (UnicodeDecodeError, json.JSONDecodeError) as e:
                self._json(400, {"error": f"not JSON: {e}"})
                return
            try:
                path = app.save(obj)
            except InputError as e:
                self._json(400, {"error": str(e)})
                return
            self._json(200, {"saved": str(path)})

        def do_PUT(self):
            self._json(405, {"error": "method not allowed"})

        do_DELETE = do_PUT

    return Handler


def make_server(app: AnnotationApp, *, port: int = 0) -> ThreadingHTTPServer:
    """An HTTP server for ``app`` on 127.0.0.1 (``port`` 0 picks a free one); call ``serve_forever``."""
    try:
        server = ThreadingHTTPServer(("127.0.0.1", int(port)), _handler(app))
    except OSError as e:
        raise InputError(f"cannot listen on 127.0.0.1:{port} ({e.strerror})") from None
    server.daemon_threads = True
    return server


def server_url(server: ThreadingHTTPServer) -> str:
    host, port = server.server_address[:2]
    return f"http://{host}:{port}/"
