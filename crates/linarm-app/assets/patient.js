// LINarm patient page: a game driven by the handle. The rail runs across the screen; a target at
// each end of the movement lights up (and adds a star) when the handle reaches it; the spring from
// the moving anchor to the handle shows the assistance — thicker and brighter when stiffer, none
// when the device yields. No text is needed to play. STOP (button or space bar) stops safely.
"use strict";

const canvas = document.getElementById("game");
const RAIL = [0.15, 0.65]; // what the screen shows of the rail [m]
const REACH_M = 0.012;     // within this of a target, it lights up
const st = {
  x: null, xe: null, k: 0, mode: "assistive", session: null, spec: null,
  start: 0.33, goal: 0.48, next: "goal", stars: 0, lit: { start: 0, goal: 0 },
  connected: false, estop: false, fault: false, running: false, stopFlash: 0, lastDraw: 0,
};

function onMessage(m) {
  if (m.type === "hello" || m.type === "status") {
    const s = m.status;
    st.estop = s.device.estop;
    st.fault = !s.device.estop && s.device.faults.length > 0;
    st.running = !!s.session;
    if (s.session && s.session.spec) {
      if (st.session !== s.session.id) { st.session = s.session.id; st.stars = 0; st.next = "goal"; }
      st.start = s.session.spec.start; st.goal = s.session.spec.goal;
    }
    if (!s.session) { st.xe = null; st.k = 0; }
    if (s.device.x !== null && !s.session) st.x = s.device.x;
  } else if (m.type === "telemetry") {
    st.x = m.x; st.xe = m.x_e; st.k = m.k; st.mode = m.mode; st.running = true;
    if (st.session !== m.session) { st.session = m.session; st.stars = 0; st.next = "goal"; }
    checkTargets();
  } else if (m.type === "handle") {
    if (!st.running) st.x = m.x;
  } else if (m.type === "session_ended") {
    st.running = false; st.xe = null; st.k = 0; st.session = null;
  } else if (m.type === "estop") st.estop = true;
}

function checkTargets() {
  if (st.x === null) return;
  const t = st.next === "goal" ? st.goal : st.start;
  if (Math.abs(st.x - t) < REACH_M) {
    st.lit[st.next] = performance.now();
    st.stars += 1;
    st.next = st.next === "goal" ? "start" : "goal";
    chime();
  }
}

let audio = null;
function chime() {
  // Optional sound cue (browsers allow it after the first touch or key).
  try {
    audio = audio || new (window.AudioContext || window.webkitAudioContext)();
    const o = audio.createOscillator(), g = audio.createGain();
    o.frequency.value = 880; g.gain.value = 0.08;
    o.connect(g); g.connect(audio.destination); o.start(); o.stop(audio.currentTime + 0.15);
  } catch (e) { /* no sound: the game does not need it */ }
}

async function stopNow() {
  st.stopFlash = performance.now();
  await api("POST", "/api/stop");
}
document.getElementById("stop").onclick = stopNow;
window.addEventListener("keydown", (e) => {
  if (e.code === "Space" || e.key === " ") { e.preventDefault(); stopNow(); }
});

function draw(now) {
  const { g, w, h } = fitCanvas(canvas);
  const u = Math.min(w, h) / 100; // 1 % of the short side
  g.fillStyle = "#0b1020"; g.fillRect(0, 0, w, h);
  const y = h * 0.5;
  const left = w * 0.08, right = w * 0.92;
  const X = (m) => left + (right - left) * (m - RAIL[0]) / (RAIL[1] - RAIL[0]);

  // The rail.
  g.fillStyle = "#2c3760"; roundRect(g, left - 3 * u, y - 2 * u, right - left + 6 * u, 4 * u, 2 * u); g.fill();

  // Targets: the next one pulses; a reached one flashes bright.
  for (const which of ["start", "goal"]) {
    const tx = X(which === "goal" ? st.goal : st.start);
    const age = (now - st.lit[which]) / 1000;
    const isNext = st.running && st.next === which;
    const pulse = isNext ? 1 + 0.12 * Math.sin(now / 180) : 1;
    const r = 11 * u * pulse;
    g.lineWidth = 1.6 * u;
    if (age < 0.8) {
      g.fillStyle = "#ffe14d"; g.beginPath(); g.arc(tx, y, r * (1 + age), 0, 2 * Math.PI); g.fill();
      drawStar(g, tx, y, r * 0.7, "#0b1020");
    } else {
      g.fillStyle = isNext ? "rgba(53,208,127,0.35)" : "rgba(63,169,255,0.12)";
      g.strokeStyle = isNext ? "#35d07f" : "#3b4a80";
      g.beginPath(); g.arc(tx, y, r, 0, 2 * Math.PI); g.fill(); g.stroke();
    }
  }

  // The spring: from the anchor (where the device pulls) to the handle; its look is the stiffness.
  if (st.x !== null && st.xe !== null && st.k > 1) {
    // The spring's stretch is drawn 6× (the real one is millimetres), and never shorter than a
    // readable spring; it hangs above the rail from the anchor (where the device pulls) to the handle.
    const b = X(st.x);
    let a = b + 6 * (X(st.xe) - b);
    const minLen = 22 * u;
    if (Math.abs(a - b) < minLen) a = b + (a >= b ? minLen : -minLen);
    const thick = 0.5 * u + Math.min(1, st.k / 600) * 1.0 * u;
    const col = st.mode === "resistive" ? "#ff9f40" : "#ffc83d";
    const sy = y - 17 * u;
    drawSpring(g, a, b, sy, thick, col, u);
    g.fillStyle = col; g.beginPath(); g.arc(a, sy, 2.6 * u, 0, 2 * Math.PI); g.fill();
    g.strokeStyle = col; g.lineWidth = thick * 1.5; g.beginPath(); g.moveTo(b, sy); g.lineTo(b, y - 7 * u); g.stroke();
  }

  // The handle.
  if (st.x !== null) {
    const hx = X(st.x);
    g.fillStyle = "#3fa9ff"; g.strokeStyle = "#ffffff"; g.lineWidth = 1.2 * u;
    g.beginPath(); g.arc(hx, y, 7 * u, 0, 2 * Math.PI); g.fill(); g.stroke();
  }

  // Stars earned this session (no text: one star per target reached).
  const n = Math.min(st.stars, 40), s = 4.5 * u;
  for (let i = 0; i < n; i++) drawStar(g, 6 * u + (i % 20) * 2.3 * s, 7 * u + Math.floor(i / 20) * 2.3 * s, s, "#ffe14d");

  // States no one needs to read: e-stop (red frame, raised hand), offline (grey, spinner).
  if (st.estop || st.fault) {
    g.strokeStyle = "#ff4d4d"; g.lineWidth = 3 * u; g.strokeRect(1.5 * u, 1.5 * u, w - 3 * u, h - 3 * u);
    drawHand(g, w / 2, h * 0.8, 9 * u);
  }
  if (!st.connected) {
    g.fillStyle = "rgba(11,16,32,0.75)"; g.fillRect(0, 0, w, h);
    g.strokeStyle = "#aab3d6"; g.lineWidth = 1.5 * u;
    g.beginPath(); g.arc(w / 2, h / 2, 8 * u, now / 300, now / 300 + 4.5); g.stroke();
  }
  if (now - st.stopFlash < 400) { g.fillStyle = "rgba(255,77,77,0.25)"; g.fillRect(0, 0, w, h); }
  requestAnimationFrame(draw);
}

function roundRect(g, x, y, w, h, r) {
  g.beginPath(); g.moveTo(x + r, y); g.arcTo(x + w, y, x + w, y + h, r); g.arcTo(x + w, y + h, x, y + h, r);
  g.arcTo(x, y + h, x, y, r); g.arcTo(x, y, x + w, y, r); g.closePath();
}

function drawSpring(g, a, b, y, thick, col, u) {
  const len = Math.abs(b - a);
  const coils = Math.max(4, Math.min(12, Math.round(len / (3 * u)))), amp = 2.6 * u;
  g.strokeStyle = col; g.lineWidth = thick; g.lineJoin = "round";
  g.beginPath(); g.moveTo(a, y);
  const lead = (b - a) * 0.1;
  g.lineTo(a + lead, y);
  for (let i = 0; i < coils * 2; i++) {
    const t = (i + 0.5) / (coils * 2);
    g.lineTo(a + lead + (b - a - 2 * lead) * t, y + (i % 2 ? amp : -amp));
  }
  g.lineTo(b - lead, y); g.lineTo(b, y); g.stroke();
}

function drawStar(g, cx, cy, r, col) {
  g.fillStyle = col; g.beginPath();
  for (let i = 0; i < 10; i++) {
    const a = -Math.PI / 2 + i * Math.PI / 5, rr = i % 2 ? r * 0.45 : r;
    g.lineTo(cx + rr * Math.cos(a), cy + rr * Math.sin(a));
  }
  g.closePath(); g.fill();
}

function drawHand(g, cx, cy, r) {
  g.fillStyle = "#ff4d4d"; g.beginPath(); g.arc(cx, cy, r * 1.3, 0, 2 * Math.PI); g.fill();
  g.fillStyle = "#fff";
  g.fillRect(cx - r * 0.55, cy - r * 0.1, r * 1.1, r * 0.9);
  for (let i = 0; i < 4; i++) g.fillRect(cx - r * 0.55 + i * r * 0.29, cy - r * 0.75, r * 0.22, r * 0.8);
}

new Live(onMessage, (up) => { st.connected = up; });
requestAnimationFrame(draw);
