// The live view page: reads the server's event stream (/events), draws each groups payload as soon as
// its camera image is decoded, and says plainly when nothing arrives or the stream drops.
//
// For tests and measurements, window.growlView holds: lastSeq (the seq last drawn), framesShown,
// eventsReceived, drawTimes[seq] (ms since the epoch, performance.timeOrigin + performance.now(), taken
// in the animation frame that drew it), shown[seq] ({groups: [ids], tentative: [ids]}), robot,
// connected, message (the banner's text, "" when hidden) and status (the server's last status map).
"use strict";

(() => {
  const KEEP_SEQS = 2000; // drawTimes and shown keep the most recent seqs only
  const TOP_DOWN_SPAN_M = 8; // robot frame: metres from the robot to the top edge
  const ARROW_M = 0.5;
  const PERSON_R_M = 0.18;
  const GROUP_MARGIN_M = 0.35;
  const GREY = "#969696";

  const params = new URLSearchParams(location.search);
  const view = {
    lastSeq: null,
    framesShown: 0,
    eventsReceived: 0,
    drawTimes: {},
    shown: {},
    robot: params.get("robot") || null,
    connected: false,
    message: "",
    status: null,
  };
  window.growlView = view;

  const el = (id) => document.getElementById(id);
  const cameraCanvas = el("camera");
  const topCanvas = el("top-down");
  const arrivals = []; // ms (performance.now) of the last events, for the fps figure
  let lastEventAt = performance.now(); // "nothing for N s" counts from the page's start before any event
  let lastEvent = null;
  let pending = null; // the newest event not drawn yet (an older one waiting is skipped)
  let busy = false;
  let lastBitmap = null;

  // -- the event stream ------------------------------------------------------------------------
  function streamUrl() {
    const q = new URLSearchParams();
    if (view.robot) q.set("robot", view.robot);
    if (params.get("image")) q.set("image", params.get("image"));
    return "/events?" + q.toString();
  }

  let source = null;
  function connect() {
    source = new EventSource(streamUrl());
    source.onopen = () => {
      view.connected = true;
      refreshMessage();
    };
    source.onerror = () => {
      view.connected = false;
      refreshMessage();
      if (source.readyState === EventSource.CLOSED) {
        // the server refused the stream (an HTTP error): EventSource gives up, so retry here
        setTimeout(connect, 2000);
      }
    };
    source.addEventListener("status", (e) => {
      view.status = JSON.parse(e.data);
      if (!view.robot) view.robot = view.status.robot;
      updateRobots(view.status.robots);
      refreshMessage();
    });
    source.addEventListener("groups", (e) => {
      const ev = JSON.parse(e.data);
      view.eventsReceived += 1;
      const now = performance.now();
      lastEventAt = now;
      arrivals.push(now);
      while (arrivals.length > 20) arrivals.shift();
      pending = ev;
      if (!busy) drawNext();
    });
  }

  // -- drawing ---------------------------------------------------------------------------------
  async function imageOf(ev) {
    if (!ev.image) return null;
    try {
      let blob;
      if (ev.image.url) {
        const resp = await fetch(ev.image.url);
        if (!resp.ok) return null;
        blob = await resp.blob();
      } else {
        const raw = atob(ev.image.jpeg_b64);
        const bytes = new Uint8Array(raw.length);
        for (let i = 0; i < raw.length; i++) bytes[i] = raw.charCodeAt(i);
        blob = new Blob([bytes], { type: "image/jpeg" });
      }
      return await createImageBitmap(blob);
    } catch (err) {
      return null;
    }
  }

  async function drawNext() {
    busy = true;
    while (pending) {
      const ev = pending;
      pending = null;
      const bitmap = await imageOf(ev);
      await new Promise((resolve) => requestAnimationFrame(() => {
        drawCamera(ev, bitmap);
        drawTopDown(ev);
        listGroups(ev);
        record(ev);
        resolve();
      }));
    }
    busy = false;
  }

  function record(ev) {
    const t = performance.timeOrigin + performance.now();
    view.drawTimes[ev.seq] = t;
    view.shown[ev.seq] = { groups: ev.groups.map((g) => g.id), tentative: ev.tentative.map((g) => g.id) };
    view.lastSeq = ev.seq;
    view.framesShown += 1;
    lastEvent = ev;
    const seqs = Object.keys(view.drawTimes);
    if (seqs.length > KEEP_SEQS) {
      for (const s of seqs.slice(0, seqs.length - KEEP_SEQS)) {
        delete view.drawTimes[s];
        delete view.shown[s];
      }
    }
    refreshStatus();
  }

  function readableOn(colour) {
    // black text on light colours, white on dark ones (relative luminance of "#rrggbb")
    const [r, g, b] = [1, 3, 5].map((i) => parseInt(colour.slice(i, i + 2), 16) / 255);
    return 0.2126 * r + 0.7152 * g + 0.0722 * b > 0.5 ? "#000" : "#fff";
  }

  function label(ctx, text, x, y, colour) {
    ctx.font = "12px system-ui, sans-serif";
    const w = ctx.measureText(text).width + 6;
    ctx.fillStyle = colour;
    ctx.fillRect(x, y - 12, w, 15);
    ctx.fillStyle = readableOn(colour);
    ctx.fillText(text, x + 3, y);
  }

  function arrow(ctx, x0, y0, x1, y1, colour, width) {
    const a = Math.atan2(y1 - y0, x1 - x0);
    const head = Math.max(5, 0.3 * Math.hypot(x1 - x0, y1 - y0));
    ctx.strokeStyle = colour;
    ctx.lineWidth = width;
    ctx.beginPath();
    ctx.moveTo(x0, y0);
    ctx.lineTo(x1, y1);
    ctx.lineTo(x1 - head * Math.cos(a - 0.4), y1 - head * Math.sin(a - 0.4));
    ctx.moveTo(x1, y1);
    ctx.lineTo(x1 - head * Math.cos(a + 0.4), y1 - head * Math.sin(a + 0.4));
    ctx.stroke();
  }

  function drawCamera(ev, bitmap) {
    const note = el("camera-note");
    const ctx = cameraCanvas.getContext("2d");
    if (!bitmap) {
      note.hidden = false;
      note.textContent = cameraMissingText(ev);
      if (lastBitmap) lastBitmap.close();
      lastBitmap = null;
      ctx.clearRect(0, 0, cameraCanvas.width, cameraCanvas.height);
      return;
    }
    note.hidden = true;
    if (cameraCanvas.width !== bitmap.width || cameraCanvas.height !== bitmap.height) {
      cameraCanvas.width = bitmap.width;
      cameraCanvas.height = bitmap.height;
    }
    ctx.drawImage(bitmap, 0, 0);
    if (lastBitmap) lastBitmap.close();
    lastBitmap = bitmap;
    for (const p of ev.people) {
      if (p.box) {
        const [x0, y0, x1, y1] = p.box;
        ctx.strokeStyle = p.colour;
        ctx.lineWidth = 2;
        ctx.strokeRect(x0, y0, x1 - x0, y1 - y0);
        label(ctx, p.id, x0 + 1, Math.max(13, y0 + 14), p.colour);
      }
      if (p.arrow_px) {
        const [[u0, v0], [u1, v1]] = p.arrow_px;
        arrow(ctx, u0, v0, u1, v1, p.colour, 2);
      }
    }
  }

  function cameraMissingText(ev) {
    const st = view.status;
    const camAge = st ? st.camera_age_s : null;
    if (camAge === null || camAge === undefined || (st && camAge > st.stale_s)) {
      return `camera image not available for robot ${ev.robot}: no frames on its camera key` +
        " (a viewer role of the secure split may not read the camera)";
    }
    return `no camera image for seq ${ev.seq} (it did not arrive or is no longer kept)`;
  }

  function topDownMapping(ev, w, h) {
    if (ev.frame_id === "robot") {
      const scale = (h - 20) / TOP_DOWN_SPAN_M;
      return { scale, px: (x, y) => [w / 2 - y * scale, h - 10 - x * scale], robot: true };
    }
    // any other frame (odom, a dataset's room): fit the people, x to the right, y up
    let lo = [Infinity, Infinity];
    let hi = [-Infinity, -Infinity];
    for (const p of ev.people) {
      lo = [Math.min(lo[0], p.x), Math.min(lo[1], p.y)];
      hi = [Math.max(hi[0], p.x), Math.max(hi[1], p.y)];
    }
    if (!ev.people.length) {
      lo = [0, 0];
      hi = [4, 4];
    }
    lo = [lo[0] - 1, lo[1] - 1];
    hi = [hi[0] + 1, hi[1] + 1];
    const scale = Math.min((w - 20) / Math.max(hi[0] - lo[0], 1e-6), (h - 20) / Math.max(hi[1] - lo[1], 1e-6));
    return { scale, px: (x, y) => [10 + (x - lo[0]) * scale, h - 10 - (y - lo[1]) * scale], robot: false, lo, hi };
  }

  function drawGrid(ctx, m, w, h) {
    // 1 m grid through the frame's origin, over the whole canvas
    ctx.strokeStyle = "#e6e6e6";
    ctx.lineWidth = 1;
    const [ox, oy] = m.px(0, 0);
    const step = m.scale;
    ctx.beginPath();
    for (let x = ox % step; x <= w; x += step) {
      ctx.moveTo(x, 0);
      ctx.lineTo(x, h);
    }
    for (let y = oy % step; y <= h; y += step) {
      ctx.moveTo(0, y);
      ctx.lineTo(w, y);
    }
    ctx.stroke();
  }

  function drawTopDown(ev) {
    const w = topCanvas.width;
    const h = topCanvas.height;
    const ctx = topCanvas.getContext("2d");
    ctx.fillStyle = "#fff";
    ctx.fillRect(0, 0, w, h);
    const m = topDownMapping(ev, w, h);
    drawGrid(ctx, m, w, h);
    el("frame-id").textContent = `(frame ${ev.frame_id}, 1 m grid)`;
    if (m.robot) {
      const [rx, ry] = m.px(0, 0);
      if (ev.camera) {
        const half = Math.atan(ev.camera.width / 2 / ev.camera.fx);
        ctx.strokeStyle = "#c8c8c8";
        ctx.lineWidth = 1;
        ctx.beginPath();
        for (const s of [-1, 1]) {
          const [x, y] = m.px(TOP_DOWN_SPAN_M * Math.cos(half), s * TOP_DOWN_SPAN_M * Math.sin(half));
          ctx.moveTo(rx, ry);
          ctx.lineTo(x, y);
        }
        ctx.stroke();
      }
      ctx.fillStyle = "#000";
      ctx.beginPath();
      ctx.moveTo(rx, ry - 9);
      ctx.lineTo(rx - 7, ry + 5);
      ctx.lineTo(rx + 7, ry + 5);
      ctx.closePath();
      ctx.fill();
    }
    const byId = new Map(ev.people.map((p) => [p.id, p]));
    const circles = [...ev.groups.map((g) => [g, false]), ...ev.tentative.map((g) => [g, true])];
    for (const [g, tentative] of circles) {
      const members = g.members.map((id) => byId.get(id)).filter(Boolean);
      const r = Math.max(...members.map((p) => Math.hypot(p.x - g.center[0], p.y - g.center[1])), 0) + GROUP_MARGIN_M;
      const [cx, cy] = m.px(g.center[0], g.center[1]);
      ctx.strokeStyle = g.colour;
      ctx.lineWidth = 2;
      ctx.setLineDash(tentative ? [6, 5] : []);
      ctx.beginPath();
      ctx.arc(cx, cy, Math.max(4, r * m.scale), 0, 2 * Math.PI);
      ctx.stroke();
      ctx.setLineDash([]);
      const text = tentative ? `${g.id}?` : `${g.id} · ${g.age_s.toFixed(1)} s`;
      label(ctx, text, cx - 20, cy - r * m.scale - 4, g.colour);
    }
    for (const p of ev.people) {
      const [x, y] = m.px(p.x, p.y);
      const [ax, ay] = m.px(p.x + ARROW_M * Math.cos(p.theta), p.y + ARROW_M * Math.sin(p.theta));
      const rpx = Math.max(3, PERSON_R_M * m.scale);
      ctx.fillStyle = p.colour;
      ctx.beginPath();
      ctx.arc(x, y, rpx, 0, 2 * Math.PI);
      ctx.fill();
      arrow(ctx, x, y, ax, ay, "#000", 1.5);
      ctx.font = "12px system-ui, sans-serif";
      ctx.fillStyle = "#000";
      ctx.fillText(p.id, x + rpx + 2, y - rpx);
    }
  }

  function listGroups(ev) {
    const list = el("groups-list");
    list.dataset.seq = String(ev.seq);
    list.replaceChildren();
    const rows = [...ev.groups.map((g) => [g, false]), ...ev.tentative.map((g) => [g, true])];
    for (const [g, tentative] of rows) {
      const li = document.createElement("li");
      li.dataset.groupId = g.id;
      if (tentative) li.className = "tentative";
      const swatch = document.createElement("span");
      swatch.className = "swatch";
      swatch.style.background = g.colour;
      swatch.style.borderColor = g.colour;
      li.append(swatch, `${g.id}${tentative ? " (tentative)" : ""}: ${g.members.join(", ")} · ${g.age_s.toFixed(1)} s`);
      list.append(li);
    }
    if (!rows.length) {
      const li = document.createElement("li");
      li.className = "dim";
      li.textContent = `no groups (${ev.people.length} people)`;
      list.append(li);
    }
  }

  // -- status line, messages, robot choice -------------------------------------------------------
  function fps() {
    if (arrivals.length < 2) return null;
    return (1000 * (arrivals.length - 1)) / (arrivals[arrivals.length - 1] - arrivals[0]);
  }

  function refreshStatus() {
    const ev = lastEvent;
    const since = (performance.now() - lastEventAt) / 1000;
    const parts = [`robot ${view.robot || "?"}`];
    if (ev) {
      const f = fps();
      parts.push(
        `seq ${ev.seq}`,
        f === null ? "fps –" : `${f.toFixed(1)} fps`,
        `latency ${ev.latency_ms.toFixed(0)} ms`,
        `last payload ${since.toFixed(1)} s ago`,
        `${ev.people.length} people, ${ev.groups.length} groups`,
      );
    } else {
      parts.push("no payload yet");
    }
    const st = view.status;
    const badCount = st ? Object.values(st.bad_payloads).reduce((a, b) => a + b, 0) : 0;
    if (badCount) parts.push(`${badCount} bad payloads`);
    if (!view.connected) parts.push("disconnected");
    el("status-line").textContent = parts.join(" · ");
    if (st) {
      const bad = st.bad_payloads;
      el("counters").textContent =
        `received ${st.groups_received} groups payloads, ${st.images_received} camera images; ` +
        `bad payloads: ${bad.groups || 0} groups, ${bad.camera || 0} camera` + (st.last_error ? ` (last: ${st.last_error})` : "");
    }
  }

  function refreshMessage() {
    const box = el("message");
    const staleS = view.status ? view.status.stale_s : 2;
    const since = (performance.now() - lastEventAt) / 1000;
    let text = "";
    let error = false;
    if (!view.connected) {
      text = "connection to the view server lost — reconnecting…";
      error = true;
    } else if (since > staleS) {
      text = `no groups from robot ${view.robot || "?"} for ${since.toFixed(0)} s — is the pipeline running?`;
    }
    view.message = text;
    box.hidden = !text;
    box.textContent = text;
    box.classList.toggle("error", error);
    refreshStatus();
  }

  function updateRobots(robots) {
    const select = el("robot");
    const wanted = [...new Set([...(robots || []), view.robot].filter(Boolean))].sort();
    const have = [...select.options].map((o) => o.value);
    if (wanted.join("\n") === have.join("\n")) return;
    select.replaceChildren(...wanted.map((r) => new Option(r, r, r === view.robot, r === view.robot)));
  }

  el("robot").addEventListener("change", (e) => {
    const q = new URLSearchParams(location.search);
    q.set("robot", e.target.value);
    location.search = q.toString(); // a fresh page for the other robot
  });

  setInterval(refreshMessage, 250);
  connect();
})();
