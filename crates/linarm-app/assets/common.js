// LINarm app: what both pages share — the API helper and a WebSocket that reconnects on its own.
"use strict";

// A token arriving in the URL (?token=…) has been turned into a cookie by the server: take it out
// of the address bar so it is not bookmarked or shown.
(function dropTokenFromUrl() {
  const u = new URL(window.location.href);
  if (u.searchParams.has("token")) {
    u.searchParams.delete("token");
    window.history.replaceState(null, "", u.pathname + u.search + u.hash);
  }
})();

async function api(method, path, body) {
  const opts = { method, headers: { "Content-Type": "application/json" } };
  if (method !== "GET") opts.body = JSON.stringify(body === undefined ? {} : body);
  try {
    const r = await fetch(path, opts);
    let data = null;
    const ct = r.headers.get("content-type") || "";
    if (ct.includes("json")) data = await r.json();
    return { ok: r.ok, status: r.status, data };
  } catch (e) {
    return { ok: false, status: 0, data: { error: "the server cannot be reached (" + e + ")" } };
  }
}

// One WebSocket per page, reconnecting with back-off; the client id survives reconnects (and
// reloads, per tab) so a session started from this page survives a short outage.
class Live {
  constructor(onMessage, onState) {
    this.onMessage = onMessage;
    this.onState = onState || (() => {});
    this.client = sessionStorage.getItem("linarm-client") || "";
    this.delay = 500;
    this.frames = 0;
    this.connect();
  }
  connect() {
    const proto = location.protocol === "https:" ? "wss:" : "ws:";
    const q = this.client ? "?client=" + encodeURIComponent(this.client) : "";
    let ws;
    try { ws = new WebSocket(proto + "//" + location.host + "/ws" + q); } catch (e) { this.retry(); return; }
    this.ws = ws;
    ws.onopen = () => { this.delay = 500; this.onState(true); };
    ws.onmessage = (ev) => {
      let m;
      try { m = JSON.parse(ev.data); } catch (e) { return; }
      if (m.type === "hello" && m.client) { this.client = m.client; sessionStorage.setItem("linarm-client", m.client); }
      if (m.type === "telemetry") this.frames++;
      this.onMessage(m);
    };
    ws.onclose = () => { this.onState(false); this.retry(); };
    ws.onerror = () => { try { ws.close(); } catch (e) { /* closing anyway */ } };
  }
  retry() {
    setTimeout(() => this.connect(), this.delay);
    this.delay = Math.min(this.delay * 2, 5000);
  }
}

// A canvas sized to its CSS box at the device's pixel ratio; returns the 2-D context in CSS px.
function fitCanvas(c) {
  const dpr = window.devicePixelRatio || 1;
  const w = c.clientWidth, h = c.clientHeight;
  if (c.width !== Math.round(w * dpr) || c.height !== Math.round(h * dpr)) {
    c.width = Math.round(w * dpr); c.height = Math.round(h * dpr);
  }
  const g = c.getContext("2d");
  g.setTransform(dpr, 0, 0, dpr, 0, 0);
  return { g, w, h };
}

// Strip charts: `rows` of series sharing a time axis [t0, t1].
function drawStrips(canvas, t0, t1, rows, xunit) {
  const unit = xunit === undefined ? " s" : xunit;
  const { g, w, h } = fitCanvas(canvas);
  g.clearRect(0, 0, w, h);
  const left = 58, right = 10, gap = 10;
  const rh = (h - gap * (rows.length + 1)) / rows.length;
  g.font = "12px system-ui, sans-serif";
  rows.forEach((row, i) => {
    const top = gap + i * (rh + gap);
    let lo = Infinity, hi = -Infinity;
    for (const s of row.series) for (const v of s.v) if (v !== null && isFinite(v)) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
    if (row.range) { lo = Math.min(lo, row.range[0]); hi = Math.max(hi, row.range[1]); }
    if (!isFinite(lo)) { lo = 0; hi = 1; }
    if (hi - lo < 1e-9) { hi += 0.5; lo -= 0.5; }
    const pad = (hi - lo) * 0.08; lo -= pad; hi += pad;
    g.strokeStyle = "#2c3760"; g.lineWidth = 1; g.strokeRect(left, top, w - left - right, rh);
    g.fillStyle = "#aab3d6";
    g.fillText(row.label, 4, top + 12);
    g.fillText(fmt(hi), 4, top + 28); g.fillText(fmt(lo), 4, top + rh - 2);
    const X = (t) => left + (w - left - right) * (t - t0) / Math.max(1e-9, t1 - t0);
    const Y = (v) => top + rh - rh * (v - lo) / (hi - lo);
    for (const s of row.series) {
      g.strokeStyle = s.color; g.lineWidth = s.width || 2; g.setLineDash(s.dash || []);
      g.beginPath(); let pen = false;
      for (let k = 0; k < s.t.length; k++) {
        const v = s.v[k];
        if (v === null || !isFinite(v)) { pen = false; continue; }
        const x = X(s.t[k]), y = Y(v);
        if (pen) g.lineTo(x, y); else { g.moveTo(x, y); pen = true; }
      }
      g.stroke(); g.setLineDash([]);
      if (s.dots) {
        g.fillStyle = s.color;
        for (let k = 0; k < s.t.length; k++) {
          const v = s.v[k];
          if (v === null || !isFinite(v)) continue;
          g.beginPath(); g.arc(X(s.t[k]), Y(v), 4, 0, 2 * Math.PI); g.fill();
        }
      }
    }
  });
  g.fillStyle = "#aab3d6";
  if (unit === null) return;
  g.fillText(fmt(t0) + unit, left, h - 1); const e = fmt(t1) + unit; g.fillText(e, w - right - g.measureText(e).width, h - 1);
}

function fmt(v) {
  if (v === null || v === undefined || !isFinite(v)) return "–";
  const a = Math.abs(v);
  return a >= 100 ? v.toFixed(0) : a >= 10 ? v.toFixed(1) : a >= 1 ? v.toFixed(2) : v.toFixed(3);
}
