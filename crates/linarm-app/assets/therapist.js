// LINarm therapist page: programme, start/stop, live traces, history and progress.
"use strict";

const $ = (id) => document.getElementById(id);
const FIELDS = ["kind", "mode", "k_d", "reps", "start", "goal", "t_move", "rest"];
const WINDOW_S = 10; // live trace width
const live = { t: [], x: [], xr: [], f: [], k: [], session: null };
let status = null;
let lastFrames = 0;
let programmes = [];

function say(text, ok) {
  const m = $("msg");
  m.textContent = text;
  m.className = "msg " + (ok ? "ok" : "err");
}

function exercise() {
  const e = {};
  for (const f of FIELDS) {
    const el = $(f);
    if (el.type === "number") {
      // Sent as typed: the server validates every value against the device's limits.
      e[f] = el.value === "" ? null : Number(el.value);
      if (f === "reps" && e[f] !== null && Number.isInteger(e[f]) === false) e[f] = el.value;
    } else e[f] = el.value;
  }
  for (const k of Object.keys(e)) if (e[k] === null) delete e[k];
  return e;
}

function setExercise(s) {
  for (const f of FIELDS) if (s[f] !== undefined) $(f).value = s[f];
  updateAmp();
}

function updateAmp() {
  const a = Math.abs(Number($("goal").value) - Number($("start").value)) * 1000;
  $("amp").textContent = "amplitude " + (isFinite(a) ? a.toFixed(0) : "–") + " mm inside the rail [0.15, 0.65] m";
}

async function start() {
  const body = Object.assign({ patient: $("patient").value.trim(), client: liveConn.client }, exercise());
  const sel = $("saved").value;
  const r = sel ? await api("POST", "/api/sessions", { programme: Number(sel), client: liveConn.client })
                : await api("POST", "/api/sessions", body);
  if (r.ok) {
    say("session " + r.data.id + " started (homing first)", true);
    live.t = []; live.x = []; live.xr = []; live.f = []; live.k = []; live.session = r.data.id;
  } else say(r.data && r.data.error ? r.data.error : "refused (" + r.status + ")");
}

async function stop() {
  const r = await api("POST", "/api/stop");
  say(r.ok ? "stopping safely…" : (r.data && r.data.error) || "refused", r.ok);
}

async function estop() {
  const r = await api("POST", "/api/estop");
  say(r.ok ? "E-STOP sent: the device is stopped and latched" : (r.data && r.data.error) || "e-stop failed: use the hardware button", r.ok);
}

async function clearEstop() {
  if (!window.confirm("Is the patient safe and the device clear? Clearing the e-stop leaves the device disabled; the next session enables it.")) return;
  const r = await api("POST", "/api/estop/clear");
  say(r.ok ? "e-stop cleared (device still disabled)" : (r.data && r.data.error) || "refused", r.ok);
}

async function save() {
  const patient = $("patient").value.trim();
  const name = $("pname").value.trim();
  const body = { patient, name, exercise: exercise() };
  const sel = $("saved").value;
  const r = sel ? await api("PUT", "/api/programmes/" + sel, body) : await api("POST", "/api/programmes", body);
  if (r.ok) { say("programme \"" + r.data.name + "\" saved", true); await loadProgrammes(r.data.id); }
  else say(r.data && r.data.error ? r.data.error : "refused (" + r.status + ")");
}

async function loadPatients() {
  const r = await api("GET", "/api/patients");
  if (!r.ok) return;
  const dl = $("patients"); dl.replaceChildren();
  for (const p of r.data) { const o = document.createElement("option"); o.value = p.id; dl.appendChild(o); }
}

async function loadProgrammes(select) {
  const p = $("patient").value.trim();
  const sel = $("saved");
  sel.replaceChildren(new Option("— new —", ""));
  if (!p) return;
  const r = await api("GET", "/api/programmes?patient=" + encodeURIComponent(p));
  programmes = r.ok ? r.data : [];
  for (const g of programmes) sel.appendChild(new Option(g.name + " (#" + g.id + ")", String(g.id)));
  if (select) { sel.value = String(select); }
}

function onSaved() {
  const g = programmes.find((x) => String(x.id) === $("saved").value);
  if (g) { setExercise(g.spec); $("pname").value = g.name; }
}

// ---- history ----
async function loadHistory() {
  const p = $("patient").value.trim();
  $("hist-who").textContent = p ? "· " + p : "";
  const body = $("hist-body");
  if (!p) { body.replaceChildren(row(["enter a patient id"], 13)); return; }
  const r = await api("GET", "/api/sessions?patient=" + encodeURIComponent(p));
  if (!r.ok) return;
  const rows = r.data;
  body.replaceChildren();
  if (!rows.length) body.appendChild(row(["no sessions yet"], 13));
  for (const s of rows) {
    const tr = document.createElement("tr");
    const cells = ["#" + s.id, new Date(s.started_unix * 1000).toLocaleString(), s.spec.kind, s.spec.mode, fmt(s.spec.k_d),
      s.status, s.reps === null ? "–" : s.reps + "/" + s.spec.reps, fmt(s.duration_s),
      s.rom_m === null ? "–" : (s.rom_m * 1000).toFixed(0), fmt(s.mean_force_n), fmt(s.max_force_n)];
    cells.forEach((c, i) => { const td = document.createElement("td"); td.textContent = c; if (i === 5) { td.className = "status-" + s.status; if (s.fault) td.title = s.fault; } tr.appendChild(td); });
    const plot = document.createElement("td"); const b = document.createElement("button"); b.className = "btn"; b.textContent = "plot";
    b.onclick = () => plotPast(s.id); plot.appendChild(b); tr.appendChild(plot);
    const dl = document.createElement("td"); const a = document.createElement("a"); a.href = "/api/sessions/" + s.id + "/log.csv"; a.textContent = "CSV";
    a.setAttribute("download", "linarm-session-" + s.id + ".csv"); dl.appendChild(a); tr.appendChild(dl);
    body.appendChild(tr);
  }
  drawProgress(rows.slice().reverse());
}

function row(texts, span) {
  const tr = document.createElement("tr"); const td = document.createElement("td"); td.colSpan = span; td.textContent = texts[0]; tr.appendChild(td); return tr;
}

async function plotPast(id) {
  const r = await api("GET", "/api/sessions/" + id + "/trace");
  if (!r.ok) { $("past-title").textContent = (r.data && r.data.error) || "no trace"; return; }
  const d = r.data;
  $("past-title").textContent = "session #" + id + " · " + d.records + " records" + (d.complete ? "" : " · log incomplete (interrupted)") +
    (d.faults.length ? " · " + d.faults.map((f) => f.name).join(", ") : "");
  const t0 = d.t.length ? d.t[0] : 0, t1 = d.t.length ? d.t[d.t.length - 1] : 1;
  drawStrips($("past"), t0, t1, [
    { label: "x (m)", series: [{ t: d.t, v: d.x, color: "#3fa9ff", width: 3 }, { t: d.t, v: d.x_ref, color: "#ff9f40", dash: [8, 6] }] },
    { label: "F (N)", series: [{ t: d.t, v: d.force, color: "#35d07f" }] },
  ]);
}

function drawProgress(rows) {
  const done = rows.filter((s) => s.status !== "running");
  const n = Math.max(1, done.length);
  const idx = done.map((_, i) => i + 1);
  drawStrips($("progress"), 0.5, n + 0.5, [
    { label: "ROM mm", series: [{ t: idx, v: done.map((s) => s.rom_m === null ? null : s.rom_m * 1000), color: "#3fa9ff", width: 3, dots: true }], range: [0, 10] },
    { label: "|F| N", series: [{ t: idx, v: done.map((s) => s.mean_force_n), color: "#35d07f", width: 3, dots: true }], range: [0, 1] },
    { label: "reps", series: [{ t: idx, v: done.map((s) => s.reps), color: "#ffc83d", width: 3, dots: true }], range: [0, 1] },
  ], null);
  const g = $("progress").getContext("2d");
  g.fillStyle = "#aab3d6"; g.font = "12px system-ui, sans-serif";
  g.fillText("oldest session", 58, $("progress").clientHeight - 1);
  const e = "newest (#" + (done.length ? done[done.length - 1].id : "–") + ")";
  g.fillText(e, $("progress").clientWidth - 10 - g.measureText(e).width, $("progress").clientHeight - 1);
}

// ---- live ----
function onMessage(m) {
  if (m.type === "hello" || m.type === "status") { status = m.status; showStatus(); }
  else if (m.type === "telemetry") {
    if (live.session !== m.session) { live.t = []; live.x = []; live.xr = []; live.f = []; live.k = []; live.session = m.session; }
    live.t.push(m.t); live.x.push(m.x); live.xr.push(m.x_ref); live.f.push(m.force); live.k.push(m.k);
    while (live.t.length && live.t[0] < m.t - WINDOW_S) { live.t.shift(); live.x.shift(); live.xr.shift(); live.f.shift(); live.k.shift(); }
    $("n-rep").textContent = m.rep + "/" + m.reps; $("n-t").textContent = fmt(m.t);
    $("n-x").textContent = fmt(m.x); $("n-f").textContent = fmt(m.force); $("n-k").textContent = fmt(m.k);
    dirty = true;
  } else if (m.type === "session_ended") {
    refreshStatus();
    say("session " + m.session + " ended: " + m.status + (m.fault ? " — " + m.fault : ""), m.status === "completed");
    loadHistory();
  } else if (m.type === "stop_requested" && m.why) say("session " + m.session + " stopped: " + m.why);
  else if (m.type === "estop") { say("E-STOP latched", false); refreshStatus(); }
  else if (m.type === "session_started" || m.type === "estop_cleared") refreshStatus();
}

async function refreshStatus() {
  const r = await api("GET", "/api/status");
  if (r.ok) { status = r.data; showStatus(); }
}

function showStatus() {
  if (!status) return;
  const d = status.device;
  const dev = $("dev");
  if (!d.connected) { dev.textContent = "device not answering"; dev.className = "pill bad"; }
  else if (d.estop) { dev.textContent = "E-STOP latched"; dev.className = "pill bad"; }
  else if (d.faults.length) { dev.textContent = "device fault"; dev.className = "pill bad"; }
  else { dev.textContent = (d.enabled ? "enabled" : "disabled") + " · " + (d.homed ? "homed" : "not homed"); dev.className = "pill " + (d.enabled ? "warn" : "ok"); }
  dev.title = d.kind;
  const s = status.session;
  $("sess").textContent = s ? "session #" + s.id + " · " + s.patient + " · " + s.phase + " · rep " + s.rep + "/" + s.reps : "no session";
  $("sess").className = "pill" + (s ? " warn" : "");
  $("startbtn").disabled = !!s || d.estop;
  $("stopbtn").disabled = !s;
  $("clear").hidden = !d.estop;
  const f = $("faults");
  const items = d.faults.map((x) => "<li><b>" + esc(x.name) + "</b>: " + esc(x.meaning) + ". <b>What to do:</b> " + esc(x.action) + ".</li>");
  if (d.link_error) items.push("<li><b>LINK</b>: " + esc(d.link_error) + ". <b>What to do:</b> check the cable and the device's power; the app reconnects on its own.</li>");
  f.innerHTML = items.length ? "<ul>" + items.join("") + "</ul>" : "";
  f.className = items.length ? "show" : "";
}

function esc(s) { return String(s).replace(/[&<>"]/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", "\"": "&quot;" })[c]); }

let dirty = true;
function frame() {
  if (dirty) {
    dirty = false;
    const t1 = live.t.length ? live.t[live.t.length - 1] : WINDOW_S, t0 = t1 - WINDOW_S;
    drawStrips($("trace"), t0, t1, [
      { label: "x (m)", series: [{ t: live.t, v: live.x, color: "#3fa9ff", width: 3 }, { t: live.t, v: live.xr, color: "#ff9f40", dash: [8, 6], width: 2 }], range: [0.3, 0.5] },
      { label: "F (N)", series: [{ t: live.t, v: live.f, color: "#35d07f" }], range: [-1, 1] },
      { label: "k (N/m)", series: [{ t: live.t, v: live.k, color: "#ffc83d" }], range: [0, 10] },
    ]);
  }
  requestAnimationFrame(frame);
}

const liveConn = new Live(onMessage, (up) => {
  $("conn").textContent = up ? "connected" : "reconnecting…";
  $("conn").className = "pill " + (up ? "ok" : "bad");
  if (up) { loadPatients(); loadHistory(); }
});
setInterval(() => { const n = liveConn.frames - lastFrames; lastFrames = liveConn.frames; $("n-rate").textContent = String(n); }, 1000);

$("startbtn").onclick = start; $("stopbtn").onclick = stop; $("estop").onclick = estop; $("clear").onclick = clearEstop;
$("save").onclick = save; $("saved").onchange = onSaved;
$("patient").onchange = () => { localStorage.setItem("linarm-patient", $("patient").value.trim()); loadProgrammes(); loadHistory(); };
$("start").oninput = updateAmp; $("goal").oninput = updateAmp;
$("patient").value = localStorage.getItem("linarm-patient") || "";
window.addEventListener("resize", () => { dirty = true; });
loadProgrammes(); updateAmp(); requestAnimationFrame(frame);
