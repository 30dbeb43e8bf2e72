"""The annotation page in a real headless Chromium (Playwright), and its server."""

from __future__ import annotations

import http.client
import json
import os
import shutil
import socket
import threading

import av
import numpy as np
import pytest

from humanimation.cli import main
from humanimation.io.annotations import annotations_from_points, load_annotations, save_annotations
from humanimation.io.tracks import Tracks, save_tracks
from humanimation.skeleton import JOINT_NAMES
from humanimation.video import open_video
from humanimation.web.annotate_server import MAX_UPLOAD_BYTES, AnnotationApp, make_server, server_url

pytestmark = pytest.mark.browser

W, H, N = 160, 120, 12
CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
                 "--disable-sync", "--no-first-run"]


@pytest.fixture(scope="module")
def video(tmp_path_factory):
    path = tmp_path_factory.mktemp("annotate") / "clip.mp4"
    rng = np.random.default_rng(0)
    with av.open(str(path), "w") as out:
        s = out.add_stream("libx264", rate=24)
        s.width, s.height, s.pix_fmt = W, H, "yuv420p"
        for t in range(N):
            img = rng.integers(0, 255, (H, W, 3), dtype=np.uint8)
            for p in s.encode(av.VideoFrame.from_ndarray(img, format="rgb24")):
                out.mux(p)
        for p in s.encode():
            out.mux(p)
    return path


class Served:
    def __init__(self, video, out, tracks=None):
        self.source = open_video(video)
        self.app = AnnotationApp(self.source, out, tracks=tracks)
        self.server = make_server(self.app)
        self.url = server_url(self.server)
        self.thread = threading.Thread(target=self.server.serve_forever, daemon=True)
        self.thread.start()

    def close(self):
        self.server.shutdown()
        self.server.server_close()
        self.source.close()


@pytest.fixture
def served(video, tmp_path):
    s = Served(video, tmp_path / "ann.json")
    yield s
    s.close()


@pytest.fixture(scope="module")
def browser():
    if not os.path.exists(CHROMIUM) and not shutil.which("chromium"):
        pytest.skip("Debian chromium is not installed (see .ci/install-system.sh)")
    from playwright.sync_api import sync_playwright
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=CHROMIUM_ARGS)
        yield b
        b.close()


@pytest.fixture
def page(browser, served):
    ctx = browser.new_context(viewport={"width": 1100, "height": 800})
    pg = ctx.new_page()
    pg.goto(served.url)
    pg.wait_for_function("window.annotatorReady === true", timeout=15000)
    yield pg
    ctx.close()


def canvas_mapping(page):
    """(left, top, px per image pixel x, y) of the canvas on the page."""
    box = page.locator("#view").bounding_box()
    return box["x"], box["y"], box["width"] / W, box["height"] / H


def screen(page, u, v):
    x0, y0, sx, sy = canvas_mapping(page)
    return x0 + (u + 0.5) * sx, y0 + (v + 0.5) * sy


def points_16():
    """16 distinct image points (u, v), pixels, on a 4x4 grid."""
    return [(20.0 + 35 * (j % 4), 15.0 + 28 * (j // 4)) for j in range(16)]


def click_all(page, pts):
    for j, (u, v) in enumerate(pts):
        assert page.locator("#prompt").get_attribute("data-joint") == JOINT_NAMES[j]
        page.mouse.click(*screen(page, u, v))


def test_click_16_points_and_save(page, served):
    assert "head" in page.locator("#prompt").inner_text()
    pts = points_16()
    click_all(page, pts)
    assert "All 16 joints placed" in page.locator("#prompt").inner_text()
    page.click("#save")
    page.wait_for_function("document.getElementById('status').className === 'ok'", timeout=5000)
    ann = load_annotations(served.app.out_path)
    assert ann.image_size == (W, H) and ann.frames == [0]
    tol = 1.0 / min(canvas_mapping(page)[2:]) + 0.01  # one screen pixel (events are whole pixels), in image pixels
    for j, n in enumerate(JOINT_NAMES):
        assert ann.keyframes[0][n] == pytest.approx(pts[j], abs=tol), n


def test_drag_a_point_moves_it(page, served):
    pts = points_16()
    click_all(page, pts)
    j = JOINT_NAMES.index("left_elbow")
    page.mouse.move(*screen(page, *pts[j]))
    page.mouse.down()
    page.mouse.move(*screen(page, pts[j][0] + 6, pts[j][1] + 9), steps=5)
    page.mouse.up()
    page.click("#save")
    page.wait_for_function("document.getElementById('status').className === 'ok'", timeout=5000)
    ann = load_annotations(served.app.out_path)
    tol = 1.0 / min(canvas_mapping(page)[2:]) + 0.01
    assert ann.keyframes[0]["left_elbow"] == pytest.approx((pts[j][0] + 6, pts[j][1] + 9), abs=tol)
    assert ann.keyframes[0]["right_elbow"] == pytest.approx(pts[JOINT_NAMES.index("right_elbow")], abs=tol)


def test_save_before_16_points_is_refused_on_the_page(page, served):
    click_all(page, points_16()[:5])
    page.click("#save")
    assert "still needs" in page.locator("#status").inner_text()
    assert not served.app.out_path.exists()


def test_correct_a_later_frame_with_tracked_points(browser, video, tmp_path):
    pts = np.array(points_16())
    uv = np.repeat(pts[None], N, axis=0) + np.arange(N)[:, None, None]   # tracked points drift by 1 px/frame
    tracks = Tracks(uv, (W, H), 24.0, np.ones((N, 16)))
    s = Served(video, tmp_path / "ann.json", tracks=tracks)
    save_annotations(tmp_path / "ann.json", annotations_from_points(pts, (W, H)))
    s.app.annotations = load_annotations(tmp_path / "ann.json")
    ctx = browser.new_context(viewport={"width": 1100, "height": 800})
    try:
        pg = ctx.new_page()
        pg.goto(s.url)
        pg.wait_for_function("window.annotatorReady === true", timeout=15000)
        for _ in range(5):
            pg.click("#next")
        pg.wait_for_function("document.getElementById('view').dataset.frame === '5'", timeout=5000)
        j = JOINT_NAMES.index("right_knee")
        pg.mouse.move(*screen(pg, *uv[5, j]))                  # the hollow tracked point is draggable
        pg.mouse.down()
        pg.mouse.move(*screen(pg, uv[5, j, 0] - 10, uv[5, j, 1]), steps=4)
        pg.mouse.up()
        pg.locator("#scrub").fill("9")                          # scrub away and back: the correction stays
        pg.wait_for_function("document.getElementById('view').dataset.frame === '9'", timeout=5000)
        pg.click("#save")
        pg.wait_for_function("document.getElementById('status').className === 'ok'", timeout=5000)
        ann = load_annotations(tmp_path / "ann.json")
        assert ann.frames == [0, 5]
        assert list(ann.keyframes[5]) == ["right_knee"]
        tol = 1.0 / min(canvas_mapping(pg)[2:]) + 0.01
        assert ann.keyframes[5]["right_knee"] == pytest.approx((uv[5, j, 0] - 10, uv[5, j, 1]), abs=tol)
    finally:
        ctx.close()
        s.close()


# ---- the server without a browser -------------------------------------------------------------

def request(served, method, path, body=None, headers=None):
    host, port = served.server.server_address[:2]
    c = http.client.HTTPConnection(host, port, timeout=5)
    c.request(method, path, body=body, headers=headers or {})
    r = c.getresponse()
    data = r.read()
    c.close()
    return r.status, data


@pytest.mark.parametrize("path", ["/../../../../etc/passwd", "/%2e%2e/%2e%2e/etc/passwd", "/annotate/../annotate_server.py",
                                  "//etc/passwd", "/api/frame/../../etc/passwd", "/annotate_server.py", "/index.html/.."])
def test_path_traversal_is_refused(served, path):
    status, body = request(served, "GET", path)
    assert status == 404
    assert b"root:" not in body and b"import" not in body


def test_only_loopback(served):
    assert served.server.server_address[0] == "127.0.0.1"


def test_server_serves_page_info_and_frames(served):
    status, body = request(served, "GET", "/")
    assert status == 200 and b'src="/annotate.js"' in body
    assert b"http://" not in body and b"https://" not in body          # ours, nothing from a CDN
    info = json.loads(request(served, "GET", "/api/info")[1])
    assert info["image_size"] == [W, H] and info["n_frames"] == N and info["joint_names"] == list(JOINT_NAMES)
    status, jpg = request(served, "GET", "/api/frame/3.jpg")
    assert status == 200 and jpg[:2] == b"\xff\xd8"
    assert request(served, "GET", f"/api/frame/{N}.jpg")[0] == 404


def test_post_is_validated_server_side(served):
    good = annotations_from_points(np.array(points_16()), (W, H)).to_dict()
    bad = json.loads(json.dumps(good))
    del bad["keyframes"]["0"]["left_ankle"]
    status, body = request(served, "POST", "/api/annotations", json.dumps(bad), {"Content-Type": "application/json"})
    assert status == 400 and "missing left_ankle" in json.loads(body)["error"]
    assert not served.app.out_path.exists()
    late = json.loads(json.dumps(good))
    late["keyframes"][str(N + 5)] = {"head": [1, 1]}
    status, body = request(served, "POST", "/api/annotations", json.dumps(late))
    assert status == 400 and "past the video's last frame" in json.loads(body)["error"]
    status, body = request(served, "POST", "/api/annotations", "{not json")
    assert status == 400
    status, body = request(served, "POST", "/api/annotations", json.dumps(good))
    assert status == 200 and load_annotations(served.app.out_path).keyframes[0]["head"] == tuple(points_16()[0])


def test_upload_over_the_limit_is_refused(served):
    host, port = served.server.server_address[:2]
    s = socket.create_connection((host, port), timeout=5)
    s.sendall(f"POST /api/annotations HTTP/1.1\r\nHost: x\r\nContent-Length: {MAX_UPLOAD_BYTES + 1}\r\n\r\n".encode())
    reply = s.recv(4096).decode()
    s.close()
    assert reply.startswith("HTTP/1.0 413") or reply.startswith("HTTP/1.1 413")
    assert not served.app.out_path.exists()


def test_post_elsewhere_is_not_found(served):
    assert request(served, "POST", "/index.html", "x")[0] == 404
    assert request(served, "PUT", "/api/annotations", "x")[0] == 405


def test_annotate_command_errors(video, tmp_path, capsys):
    assert main(["annotate", str(tmp_path / "none.mp4"), "--no-browser"]) == 1
    assert "does not exist" in capsys.readouterr().err
    assert main(["annotate", str(video), "--no-browser", "--port", "70000"]) == 1
    assert "--port must be 0..65535" in capsys.readouterr().err
    bad = tmp_path / "t.json"
    save_tracks(bad, Tracks(np.zeros((2, 16, 2)), (10, 10), 24.0))
    assert main(["annotate", str(video), "--no-browser", "--tracks", str(bad)]) == 1
    assert "tracks are for 10x10 px" in capsys.readouterr().err


def test_annotate_command_serves_until_interrupted(video, tmp_path):
    import signal
    import subprocess
    import sys
    import time
    out = tmp_path / "cli_ann.json"
    proc = subprocess.Popen([sys.executable, "-m", "humanimation", "annotate", str(video), "-o", str(out),
                             "--no-browser"], stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stderr.readline()
        assert line.startswith("annotation page: http://127.0.0.1:"), line
        url = line.split()[2]
        host, port = url.split("//")[1].rstrip("/").split(":")
        body = json.dumps(annotations_from_points(np.array(points_16()), (W, H)).to_dict())
        for _ in range(50):
            try:
                c = http.client.HTTPConnection(host, int(port), timeout=5)
                c.request("POST", "/api/annotations", body)
                assert c.getresponse().status == 200
                c.close()
                break
            except ConnectionRefusedError:
                time.sleep(0.1)
        assert load_annotations(out).keyframes[0]["left_ankle"] == tuple(points_16()[-1])
    finally:
        proc.send_signal(signal.SIGINT)
        rest = proc.communicate(timeout=10)[1]
    assert proc.returncode == 0
    assert f"saved 1 time(s) to {out}" in rest


def test_next_doubtful_frame_steps_through_lost_and_unsure_stretches(browser, video, tmp_path):
    """The tracks lose the left wrist over frames 3-5 and are unsure of the right knee from
    frame 8 on: "Next doubtful frame" goes to 3, then 8, then wraps to 3; the page names the
    joints and how long their stretch is."""
    pts = np.array(points_16())
    uv = np.repeat(pts[None], N, axis=0)
    conf = np.ones((N, 16))
    uv[3:6, JOINT_NAMES.index("left_wrist")] = np.nan
    conf[8:, JOINT_NAMES.index("right_knee")] = 0.3
    s = Served(video, tmp_path / "ann.json", tracks=Tracks(uv, (W, H), 24.0, conf))
    ctx = browser.new_context(viewport={"width": 1100, "height": 800})
    try:
        pg = ctx.new_page()
        pg.goto(s.url)
        pg.wait_for_function("window.annotatorReady === true", timeout=15000)
        assert "2 stretch starts" in pg.locator("#doubt-count").text_content()
        for want, joint, frames in ((3, "left wrist", 3), (8, "right knee", N - 8), (3, "left wrist", 3)):
            pg.click("#doubt")
            pg.wait_for_function(f"document.getElementById('view').dataset.frame === '{want}'", timeout=5000)
            status = pg.locator("#status").text_content()
            assert f"Frame {want}:" in status and f"{joint} ({frames} frames)" in status
    finally:
        ctx.close()
        s.close()


def test_doubtful_starts_are_where_a_joints_lost_or_unsure_stretch_begins():
    from humanimation.track.review import DOUBT_CONFIDENCE, DOUBT_MIN_FRAMES, doubtful, doubtful_starts
    assert DOUBT_MIN_FRAMES == 3
    uv = np.zeros((10, 16, 2))
    conf = np.ones((10, 16))
    uv[2:4, 5] = np.nan                                        # lost, frames 2-3
    conf[2, 9] = DOUBT_CONFIDENCE - 0.01                       # unsure, frame 2 only
    conf[6:, 9] = 0.0                                          # unsure again from 6 to the end
    conf[7, 1] = DOUBT_CONFIDENCE                              # exactly at the threshold: fine
    assert doubtful(uv, conf).sum() == 2 + 1 + 4
    assert doubtful_starts(uv, conf, min_frames=1) == [
        {"frame": 2, "joints": [JOINT_NAMES[5], JOINT_NAMES[9]], "frames": [2, 1]},
        {"frame": 6, "joints": [JOINT_NAMES[9]], "frames": [4]}]
    assert doubtful_starts(uv, min_frames=1) == [{"frame": 2, "joints": [JOINT_NAMES[5]], "frames": [2]}]  # no conf
    # stretches shorter than DOUBT_MIN_FRAMES are not listed
    assert doubtful_starts(uv, conf) == [{"frame": 6, "joints": [JOINT_NAMES[9]], "frames": [4]}]
    assert doubtful_starts(np.zeros((5, 16, 2))) == []
