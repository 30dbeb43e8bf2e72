// The annotation page: place the 16 joints on frame 0, drag to fix, correct later frames, save.
// Pixel convention (docs/conventions.md): (u, v) = (column, row), origin at the centre of the
// top-left pixel, so image pixel i spans canvas x in [i*sx, (i+1)*sx) and u = x / sx - 0.5.
"use strict";
(() => {
  const S = {
    info: null, t: 0, keyframes: {}, placedOrder: {}, tracked: null, img: null,
    sx: 1, sy: 1, drag: null, hover: null,
  };
  const $ = (id) => document.getElementById(id);
  const canvas = $("view");
  const ctx = canvas.getContext("2d");
  const PICK_RADIUS_CSS = 10;

  function sideColour(name, alpha) {
    if (name.startsWith("right_")) return `rgba(234,67,53,${alpha})`;
    if (name.startsWith("left_")) return `rgba(66,133,244,${alpha})`;
    return `rgba(251,188,4,${alpha})`;
  }

  function names() { return S.info.joint_names; }
  function frameKeys(t) { return S.keyframes[String(t)] || {}; }

  function firstMissing() {
    const kf = frameKeys(0);
    return names().find((n) => !(n in kf)) || null;
  }

  // The joint a click on empty canvas places, or null.
  function target() {
    const chosen = $("place").value;
    if (chosen) return chosen;
    if (S.t === 0) return firstMissing();
    return null;
  }

  // Points shown on this frame: {name: {u, v, own}}; own = placed by the user here.
  function shown() {
    const out = {};
    const kf = frameKeys(S.t);
    names().forEach((n, j) => {
      if (n in kf) {
        if (kf[n] !== null) out[n] = { u: kf[n][0], v: kf[n][1], own: true };
      } else if (S.tracked && S.tracked[j]) {
        out[n] = { u: S.tracked[j][0], v: S.tracked[j][1], own: false };
      }
    });
    return out;
  }

  function toImage(ev) {
    const r = canvas.getBoundingClientRect();
    const [W, H] = S.info.image_size;
    const x = (ev.clientX - r.left) * (canvas.width / r.width);
    const y = (ev.clientY - r.top) * (canvas.height / r.height);
    const u = Math.min(Math.max(x / S.sx - 0.5, -0.5), W - 0.5);
    const v = Math.min(Math.max(y / S.sy - 0.5, -0.5), H - 0.5);
    return [Math.round(u * 100) / 100, Math.round(v * 100) / 100];
  }

  function toCanvas(u, v) { return [(u + 0.5) * S.sx, (v + 0.5) * S.sy]; }

  function draw() {
    ctx.clearRect(0, 0, canvas.width, canvas.height);
    if (S.img) ctx.drawImage(S.img, 0, 0, canvas.width, canvas.height);
    const pts = shown();
    const parents = S.info.parents;
    ctx.lineWidth = 2;
    names().forEach((n, j) => {
      const p = parents[j];
      if (p < 0) return;
      const a = pts[n], b = pts[names()[p]];
      if (!a || !b) return;
      const [x0, y0] = toCanvas(a.u, a.v), [x1, y1] = toCanvas(b.u, b.v);
      ctx.strokeStyle = sideColour(n, a.own && b.own ? 0.9 : 0.5);
      ctx.setLineDash(a.own && b.own ? [] : [4, 3]);
      ctx.beginPath(); ctx.moveTo(x0, y0); ctx.lineTo(x1, y1); ctx.stroke();
    });
    ctx.setLineDash([]);
    for (const [n, p] of Object.entries(pts)) {
      const [x, y] = toCanvas(p.u, p.v);
      ctx.beginPath(); ctx.arc(x, y, n === S.hover ? 7 : 5, 0, 2 * Math.PI);
      if (p.own) { ctx.fillStyle = sideColour(n, 1); ctx.fill(); }
      ctx.strokeStyle = p.own ? "#fff" : sideColour(n, 1); ctx.lineWidth = 2; ctx.stroke();
    }
    updateText();
  }

  function updateText() {
    const tg = target();
    const kf0 = frameKeys(0);
    const done = names().filter((n) => n in kf0).length;
    let msg;
    if (S.t === 0 && done < names().length && tg === firstMissing()) {
      msg = `Click: ${tg.replace("_", " ")} (${done + 1} of ${names().length})`;
    } else if (tg) {
      msg = `Click to place ${tg.replace("_", " ")} on frame ${S.t}`;
    } else if (done < names().length) {
      msg = `Frame 0 still needs ${names().length - done} joints: go to frame 0`;
    } else {
      msg = `All ${names().length} joints placed. Drag to fix; step to later frames to correct; then Save.`;
    }
    $("prompt").textContent = msg;
    $("prompt").dataset.joint = tg || "";
    const kf = frameKeys(S.t);
    document.querySelectorAll("#joints li").forEach((li) => {
      const n = li.dataset.joint;
      li.className = n === tg ? "current" : (n in kf ? "done" : "");
      li.textContent = n + (n in kf ? (kf[n] === null ? ": not visible" : `: ${kf[n][0].toFixed(1)}, ${kf[n][1].toFixed(1)}`) : "");
    });
    $("count").textContent = `/ ${S.info.n_frames - 1}`;
  }

  function setPoint(name, uv) {
    const key = String(S.t);
    if (!S.keyframes[key]) S.keyframes[key] = {};
    const fresh = !(name in S.keyframes[key]);
    S.keyframes[key][name] = uv;
    if (!S.placedOrder[key]) S.placedOrder[key] = [];
    if (fresh) S.placedOrder[key].push(name);
  }

  function pick(ev) {
    const r = canvas.getBoundingClientRect();
    const cx = ev.clientX - r.left, cy = ev.clientY - r.top;
    let best = null, bestD = PICK_RADIUS_CSS;
    for (const [n, p] of Object.entries(shown())) {
      const [x, y] = toCanvas(p.u, p.v);
      const d = Math.hypot(x * r.width / canvas.width - cx, y * r.height / canvas.height - cy);
      if (d <= bestD) { best = n; bestD = d; }
    }
    return best;
  }

  canvas.addEventListener("mousedown", (ev) => {
    if (ev.button !== 0) return;
    const tg = target();
    const chosen = $("place").value;
    // Placing comes first: the next joint of frame 0, or the joint chosen under "Place joint".
    if (tg && (chosen || !(tg in frameKeys(S.t)))) {
      setPoint(tg, toImage(ev));
      $("place").value = "";
      setStatus("", "");
      draw();
      return;
    }
    const hit = pick(ev);
    if (hit) S.drag = { name: hit, moved: false };
  });
  canvas.addEventListener("mousemove", (ev) => {
    if (S.drag) {
      setPoint(S.drag.name, toImage(ev));
      S.drag.moved = true;
      draw();
      return;
    }
    const h = pick(ev);
    if (h !== S.hover) { S.hover = h; draw(); }
  });
  window.addEventListener("mouseup", () => { S.drag = null; });

  async function loadFrame(t) {
    const n = S.info.n_frames;
    t = Math.max(0, Math.min(n - 1, Math.round(Number(t) || 0)));
    S.t = t;
    $("frame").value = t; $("scrub").value = t;
    const img = new Image();
    img.src = `/api/frame/${t}.jpg`;
    try { await img.decode(); } catch (e) { setStatus(`frame ${t} could not be loaded`, "error"); return; }
    if (S.t !== t) return; // a later request won
    S.img = img;
    S.tracked = null;
    if (S.info.has_tracks) {
      const r = await fetch(`/api/tracks/${t}`);
      if (r.ok) S.tracked = (await r.json()).uv;
    }
    canvas.dataset.frame = String(t);
    draw();
  }

  function setStatus(msg, cls) { $("status").textContent = msg; $("status").className = cls; }

  function payload() {
    const kf = {};
    for (const [k, v] of Object.entries(S.keyframes)) if (Object.keys(v).length) kf[k] = v;
    return { format: "humanimation/annotations@1", image_size: S.info.image_size, keyframes: kf };
  }

  async function save() {
    const missing = names().filter((n) => !(n in frameKeys(0)) || frameKeys(0)[n] === null);
    if (missing.length) { setStatus(`Frame 0 still needs: ${missing.join(", ")}`, "error"); return false; }
    const r = await fetch("/api/annotations", {
      method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(payload()),
    });
    const body = await r.json().catch(() => ({ error: `HTTP ${r.status}` }));
    if (r.ok) setStatus(`Saved ${body.saved}`, "ok"); else setStatus(`Not saved: ${body.error}`, "error");
    return r.ok;
  }

  function undo() {
    const key = String(S.t);
    const order = S.placedOrder[key] || [];
    const last = order.pop();
    if (last && S.keyframes[key]) delete S.keyframes[key][last];
    draw();
  }

  function hide() {
    const n = $("place").value;
    if (S.t === 0) { setStatus("Frame 0 needs every joint; mark joints not visible on later frames", "error"); return; }
    if (!n) { setStatus("Choose the joint under 'Place joint' first", "error"); return; }
    setPoint(n, null); $("place").value = ""; draw();
  }

  // The next frame (after the one shown, wrapping around) where a tracked joint's lost or
  // unsure stretch starts (the server's list: humanimation/track/review.py).
  async function nextDoubtful() {
    const list = S.info.doubtful || [];
    if (!list.length) return;
    const next = list.find((d) => d.frame > S.t) || list[0];
    await loadFrame(next.frame);
    const what = next.joints.map((n, i) => `${n.replace("_", " ")} (${next.frames[i]} frames)`).join(", ");
    setStatus(`Frame ${next.frame}: lost or unsure in the tracks from here: ${what}`, "doubt");
  }

  function clearFrame() {
    delete S.keyframes[String(S.t)]; delete S.placedOrder[String(S.t)]; draw();
  }

  async function init() {
    const r = await fetch("/api/info");
    S.info = await r.json();
    const ann = S.info.annotations;
    if (ann) for (const [k, v] of Object.entries(ann.keyframes)) S.keyframes[k] = Object.assign({}, v);
    const sel = $("place");
    sel.add(new Option("(next in order)", ""));
    const list = $("joints");
    for (const n of names()) {
      sel.add(new Option(n, n));
      const li = document.createElement("li"); li.dataset.joint = n; list.appendChild(li);
    }
    $("scrub").max = S.info.n_frames - 1;
    $("frame").max = S.info.n_frames - 1;
    const [W, H] = S.info.image_size;
    const maxW = Math.max(240, window.innerWidth - 360), maxH = Math.max(240, window.innerHeight - 110);
    const scale = Math.min(maxW / W, maxH / H, 4);
    canvas.width = Math.max(1, Math.round(W * scale));
    canvas.height = Math.max(1, Math.round(H * scale));
    S.sx = canvas.width / W; S.sy = canvas.height / H;
    $("prev").onclick = () => loadFrame(S.t - 1);
    $("next").onclick = () => loadFrame(S.t + 1);
    $("frame").onchange = () => loadFrame($("frame").value);
    $("scrub").oninput = () => loadFrame($("scrub").value);
    $("place").onchange = draw;
    $("save").onclick = save;
    $("undo").onclick = undo;
    $("hide").onclick = hide;
    $("clear").onclick = clearFrame;
    const nd = (S.info.doubtful || []).length;
    $("doubt").disabled = nd === 0;
    $("doubt").onclick = nextDoubtful;
    $("doubt-count").textContent = S.info.has_tracks
      ? `${nd} stretch start${nd === 1 ? "" : "s"} (confidence < ${S.info.doubt_confidence} or lost)` : "no tracks given";
    window.addEventListener("keydown", (ev) => {
      if (ev.target.tagName === "INPUT" || ev.target.tagName === "SELECT") return;
      if (ev.key === "ArrowLeft") loadFrame(S.t - 1);
      if (ev.key === "ArrowRight") loadFrame(S.t + 1);
      if (ev.key === "d" || ev.key === "D") nextDoubtful();
    });
    await loadFrame(0);
    window.annotatorReady = true;
  }

  // For tests and the curious: the live state.
  window.annotator = { state: S, save, loadFrame, payload, nextDoubtful };
  init().catch((e) => setStatus(`could not start: ${e}`, "error"));
})();
