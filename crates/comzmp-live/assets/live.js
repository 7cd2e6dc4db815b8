// comzmp live: the subject and experimenter views. One WebSocket to /ws; frames of the newest
// state at the display rate; commands back as JSON ({"cmd": ...}). No external resources.
"use strict";

const view = document.body.dataset.view;
const live = {
  hello: null,      // configuration from the server
  region: null,     // the stable region to draw
  frame: null,      // the newest frame
  trail: [],        // [t, x, xd] points of the phase-plane trail
  history: [],      // [t, omega, k1, k2, zmin, zmax, ref] estimate history
  frames: 0,        // frames received
  range: null,      // lateral range shown [lo, hi] (m)
};
window.comzmpLive = live;

let socket = null;
function connect() {
  const proto = location.protocol === "https:" ? "wss:" : "ws:";
  socket = new WebSocket(`${proto}//${location.host}/ws`);
  socket.onopen = () => setStatus("live", "live");
  socket.onclose = () => { setStatus("disconnected: reconnecting", "down"); setTimeout(connect, 1000); };
  socket.onmessage = (ev) => {
    let m;
    try { m = JSON.parse(ev.data); } catch (_) { return; }
    if (m.type === "hello") onHello(m);
    else if (m.type === "region") live.region = m.region;
    else if (m.type === "frame") onFrame(m);
  };
}

function send(cmd) {
  if (socket && socket.readyState === WebSocket.OPEN) socket.send(JSON.stringify(cmd));
}

function setStatus(text, cls) {
  const el = document.getElementById("status");
  if (!el) return;
  el.textContent = text;
  el.className = "status " + (cls || "");
}

function onHello(h) {
  live.hello = h;
  live.range = h.view_range_m.slice();
  live.trail = h.trail || [];
  live.history = h.history || [];
  const src = document.getElementById("source");
  if (src) src.textContent = `source: ${h.source}, filter ${h.filter.order}nd order ${h.filter.cutoff_hz} Hz (causal)`;
  const pr = document.getElementById("push-row");
  if (pr) pr.style.display = h.can_push ? "" : "none";
}

function onFrame(f) {
  live.frame = f;
  live.frames += 1;
  const keep = live.hello ? live.hello.trail_s : 5;
  const lastT = live.trail.length ? live.trail[live.trail.length - 1][0] : -Infinity;
  if (f.points.length && f.points[0][0] < lastT) {
    // The stream started again (its time went back).
    live.trail = [];
    live.history = [];
  }
  for (const p of f.points) live.trail.push(p);
  if (live.trail.length) {
    const t1 = live.trail[live.trail.length - 1][0];
    let i = 0;
    while (i < live.trail.length && live.trail[i][0] < t1 - keep) i++;
    if (i) live.trail.splice(0, i);
  }
  if (f.history) {
    const last = live.history[live.history.length - 1];
    if (!last || f.history[0] > last[0]) live.history.push(f.history);
    if (live.history.length > 480) live.history.splice(0, live.history.length - 480);
  }
  const s = f.state;
  if (s && s.x_m !== null && live.range) {
    // Keep the COM on screen: widen the range when it leaves it.
    const pad = 0.05;
    if (s.x_m < live.range[0]) live.range[0] = s.x_m - pad;
    if (s.x_m > live.range[1]) live.range[1] = s.x_m + pad;
  }
  const age = f.newest_age_us === null ? "" : `, newest sample ${(f.newest_age_us / 1000).toFixed(1)} ms old`;
  setStatus(`live: ${f.rate_hz ? f.rate_hz.toFixed(0) + " Hz" : "waiting for samples"}${age}`, "live");
}

// Support limits to show: the given controller's, else the running estimate's.
function support() {
  const p = live.hello && live.hello.params;
  if (p) return [p.zmp_min_m, p.zmp_max_m];
  const e = live.frame && live.frame.state && live.frame.state.estimate;
  if (e && e.zmp_min_m !== null && e.zmp_max_m !== null && e.zmp_max_m > e.zmp_min_m) return [e.zmp_min_m, e.zmp_max_m];
  return null;
}

function fmtCm(v) { return (v >= 0 ? "+" : "\u2212") + Math.abs(v * 100).toFixed(1) + " cm"; }

// ---- subject view ----
function drawSubject() {
  const f = live.frame;
  if (!f || !live.range) return;
  const [lo, hi] = live.range;
  const pct = (x) => `${(100 * (x - lo) / (hi - lo)).toFixed(3)}%`;
  const sup = support();
  const supEl = document.getElementById("support");
  if (sup) {
    supEl.style.display = "";
    supEl.style.left = pct(sup[0]);
    supEl.style.width = `${(100 * (sup[1] - sup[0]) / (hi - lo)).toFixed(3)}%`;
  } else supEl.style.display = "none";
  document.getElementById("centre-line").style.left = pct(0);
  document.getElementById("reference").style.left = pct(f.reference_m);
  const s = f.state;
  const com = document.getElementById("com");
  if (s && s.x_m !== null) {
    com.style.left = pct(s.x_m);
    document.getElementById("offset").textContent = fmtCm(s.x_m - f.reference_m);
  }
  const fallen = f.note && /fell/.test(f.note.text) && !f.trial.running;
  document.body.classList.toggle("fallen", Boolean(fallen));
  // Height: a gauge of +-15 cm about the reference (or the first height seen).
  const zm = document.getElementById("zmarker");
  const zr = document.getElementById("zref");
  const z = s ? s.z_m : null;
  if (z !== null && z !== undefined) {
    const centre = f.height_reference_m !== null ? f.height_reference_m : (live.zCentre ??= z);
    const span = 0.15;
    const top = (v) => `${(100 * (0.5 - (v - centre) / (2 * span))).toFixed(3)}%`;
    const clamp = (v) => Math.min(centre + span, Math.max(centre - span, v));
    zm.style.top = top(clamp(z));
    zm.style.display = "";
    if (f.height_reference_m !== null) {
      zr.style.display = "block";
      zr.style.top = top(f.height_reference_m);
      document.getElementById("zoffset").textContent = fmtCm(z - f.height_reference_m);
    } else {
      zr.style.display = "none";
      document.getElementById("zoffset").textContent = `${z.toFixed(2)} m`;
    }
  } else zm.style.display = "none";
}

// ---- experimenter view ----
const colours = { region: "#cfe8cf", line: "#888", trail: "#48c", now: "#e80", valid: "#c0c",
  k1: "#c33", k2: "#36c", omega: "#393" };

function phaseBox() {
  const r = live.region;
  if (r && r.box) return { x: r.box.x, xd: r.box.xd };
  const [lo, hi] = live.range || [-0.3, 0.3];
  return { x: [lo, hi], xd: [-0.6, 0.6] };
}

function axes(ctx, w, h, m, bx, xlabel, ylabel) {
  ctx.strokeStyle = "#999"; ctx.fillStyle = "#444"; ctx.lineWidth = 1; ctx.font = "12px sans-serif";
  ctx.strokeRect(m.l, m.t, w - m.l - m.r, h - m.t - m.b);
  const sx = (x) => m.l + (x - bx.x[0]) / (bx.x[1] - bx.x[0]) * (w - m.l - m.r);
  const sy = (y) => h - m.b - (y - bx.xd[0]) / (bx.xd[1] - bx.xd[0]) * (h - m.t - m.b);
  const ticks = (a, b) => { const s = niceStep((b - a) / 6); const out = []; for (let v = Math.ceil(a / s) * s; v <= b + 1e-12; v += s) out.push(v); return out; };
  ctx.textAlign = "center"; ctx.textBaseline = "top";
  for (const v of ticks(bx.x[0], bx.x[1])) { ctx.beginPath(); ctx.moveTo(sx(v), h - m.b); ctx.lineTo(sx(v), h - m.b + 4); ctx.stroke(); ctx.fillText(+v.toFixed(3), sx(v), h - m.b + 6); }
  ctx.textAlign = "right"; ctx.textBaseline = "middle";
  for (const v of ticks(bx.xd[0], bx.xd[1])) { ctx.beginPath(); ctx.moveTo(m.l - 4, sy(v)); ctx.lineTo(m.l, sy(v)); ctx.stroke(); ctx.fillText(+v.toFixed(3), m.l - 6, sy(v)); }
  ctx.textAlign = "center"; ctx.textBaseline = "bottom"; ctx.fillText(xlabel, (m.l + w - m.r) / 2, h - 2);
  ctx.save(); ctx.translate(12, (m.t + h - m.b) / 2); ctx.rotate(-Math.PI / 2); ctx.textBaseline = "top"; ctx.fillText(ylabel, 0, -8); ctx.restore();
  return { sx, sy };
}

function niceStep(raw) {
  const p = Math.pow(10, Math.floor(Math.log10(raw)));
  for (const k of [1, 2, 5, 10]) if (raw <= k * p) return k * p;
  return 10 * p;
}

function drawPhase() {
  const c = document.getElementById("phase");
  const ctx = c.getContext("2d");
  const w = c.width, h = c.height, m = { l: 60, r: 12, t: 12, b: 40 };
  ctx.clearRect(0, 0, w, h);
  const bx = phaseBox();
  const { sx, sy } = axes(ctx, w, h, m, bx, "x (m)", "\u1E8B (m/s)");
  ctx.save();
  ctx.beginPath(); ctx.rect(m.l, m.t, w - m.l - m.r, h - m.t - m.b); ctx.clip();
  const r = live.region;
  const label = document.getElementById("region-label");
  if (r && r.rows) {
    ctx.fillStyle = colours.region;
    const dy = r.row_height_m_s;
    for (const [y, ivs] of r.rows) for (const [a, b] of ivs) {
      const y0 = sy(y + dy / 2), y1 = sy(y - dy / 2);
      ctx.fillRect(sx(a), y0, sx(b) - sx(a), y1 - y0 + 0.5);
    }
    const k = r.controller;
    label.textContent = `(${r.kind}, of the ${r.source === "params" ? "given controller" : "running estimate"}: \u03C9 ${k.omega.toFixed(2)}, k1 ${k.k1.toFixed(2)}, k2 ${k.k2.toFixed(2)})`;
    // Switching lines: dx + k1 (x - dx) + k2 xd = limit.
    ctx.strokeStyle = colours.line; ctx.setLineDash([6, 4]); ctx.lineWidth = 1.5;
    for (const lim of [k.zmp_min_m, k.zmp_max_m]) {
      const xd = (x) => (lim - k.reference_m - k.k1 * (x - k.reference_m)) / k.k2;
      ctx.beginPath(); ctx.moveTo(sx(bx.x[0]), sy(xd(bx.x[0]))); ctx.lineTo(sx(bx.x[1]), sy(xd(bx.x[1]))); ctx.stroke();
    }
    ctx.setLineDash([]);
  } else if (r && r.error) {
    label.textContent = `(no region: ${r.error})`;
  } else {
    label.textContent = "(no region yet: give --params or run trials until the estimate is usable)";
  }
  const f = live.frame;
  // Reference: a vertical line at the displayed target.
  if (f) { ctx.strokeStyle = "#3cf"; ctx.lineWidth = 1; ctx.beginPath(); ctx.moveTo(sx(f.reference_m), sy(bx.xd[0])); ctx.lineTo(sx(f.reference_m), sy(bx.xd[1])); ctx.stroke(); }
  if (live.trail.length > 1) {
    ctx.strokeStyle = colours.trail; ctx.lineWidth = 1.5; ctx.beginPath();
    live.trail.forEach((p, i) => (i ? ctx.lineTo(sx(p[1]), sy(p[2])) : ctx.moveTo(sx(p[1]), sy(p[2]))));
    ctx.stroke();
  }
  if (f && f.trial.valid_state) {
    const [vx, vv] = f.trial.valid_state;
    ctx.strokeStyle = colours.valid; ctx.lineWidth = 2.5; ctx.beginPath(); ctx.arc(sx(vx), sy(vv), 8, 0, 2 * Math.PI); ctx.stroke();
  }
  if (f && f.state && f.state.x_m !== null) {
    ctx.fillStyle = colours.now; ctx.beginPath(); ctx.arc(sx(f.state.x_m), sy(f.state.xd_m_s), 6, 0, 2 * Math.PI); ctx.fill();
  }
  ctx.restore();
}

function drawHistory() {
  const c = document.getElementById("history");
  const ctx = c.getContext("2d");
  const w = c.width, h = c.height, m = { l: 44, r: 10, t: 8, b: 34 };
  ctx.clearRect(0, 0, w, h);
  const hist = live.history;
  const t1 = hist.length ? hist[hist.length - 1][0] : 1;
  const t0 = hist.length ? Math.max(hist[0][0], t1 - 120) : 0;
  let hiV = 3;
  for (const p of hist) for (const k of [1, 2, 3]) if (p[k] !== null && p[k] > hiV && p[k] < 20) hiV = p[k];
  const bx = { x: [t0, Math.max(t1, t0 + 1)], xd: [0, Math.ceil(hiV)] };
  const { sx, sy } = axes(ctx, w, h, m, bx, "stream time (s)", "value");
  ctx.save(); ctx.beginPath(); ctx.rect(m.l, m.t, w - m.l - m.r, h - m.t - m.b); ctx.clip();
  for (const [k, col] of [[2, colours.k1], [3, colours.k2], [1, colours.omega]]) {
    ctx.strokeStyle = col; ctx.lineWidth = 1.5; ctx.beginPath(); let pen = false;
    for (const p of hist) {
      if (p[0] < t0 || p[k] === null) { pen = false; continue; }
      if (pen) ctx.lineTo(sx(p[0]), sy(p[k])); else { ctx.moveTo(sx(p[0]), sy(p[k])); pen = true; }
    }
    ctx.stroke();
  }
  ctx.restore();
}

function drawTables() {
  const f = live.frame;
  if (!f) return;
  const e = f.state ? f.state.estimate : {};
  const p = live.hello && live.hello.params;
  const rows = [["\u03C9 (1/s)", "omega", 3], ["x_Zmin (m)", "zmp_min_m", 4], ["x_Zmax (m)", "zmp_max_m", 4],
    ["k1", "k1", 3], ["k2 (s)", "k2", 3], ["reference (m)", "reference_m", 4]];
  const fmt = (v, d) => (v === null || v === undefined ? "\u2013" : v.toFixed(d));
  const body = rows.map(([n, k, d]) => `<tr><td>${n}</td><td>${fmt(e[k], d)}</td><td>${p ? fmt(p[k], d) : "\u2013"}</td></tr>`).join("");
  const tb = document.querySelector("#estimate tbody");
  const spm = e.samples_per_mode || [0, 0, 0];
  tb.innerHTML = body + `<tr><td>samples (gains)</td><td>${e.samples ?? 0} (${e.linear_samples ?? 0})</td><td></td></tr>` +
    `<tr><td>samples S1 / S2 / S3</td><td>${spm[0]} / ${spm[1]} / ${spm[2]}</td><td></td></tr>` +
    `<tr><td>\u03C9 from</td><td>${e.omega_physical ? "F_z / (m z) (g / z without F_z)" : "fit of the acceleration"}</td><td></td></tr>`;
  const t = f.trial;
  const ts = document.getElementById("trial-status");
  ts.textContent = t.number === 0 ? "No trial yet." :
    `Trial ${t.number} ${t.running ? "running" : "stopped"}` +
    (t.valid_start_s !== null ? `, valid start at ${t.valid_start_s.toFixed(2)} s` : ", no valid start yet") +
    (f.estimating ? ": feeding the estimate" : "");
  document.getElementById("note").textContent = f.note ? `${f.note.t_s.toFixed(2)} s: ${f.note.text}` : "";
  const s = f.stats;
  document.getElementById("stats").textContent =
    `samples ${s.samples}, clients ${s.clients}, frames sent ${s.frames_sent}, skipped ${s.frames_skipped}, stream restarts ${s.restarts}\n` +
    `sample to frame leaving: median ${(s.latency_p50_us / 1000).toFixed(2)} ms, p99 ${(s.latency_p99_us / 1000).toFixed(2)} ms\n` +
    (s.qtm_connections > 0
      ? `QTM frames ${s.qtm_frames}, malformed ${s.qtm_malformed}, without the COM ${s.qtm_no_com}, connections ${s.qtm_connections}\n`
      : `UDP lines accepted ${s.udp_accepted}, malformed ${s.udp_malformed}, non-finite ${s.udp_non_finite}, ` +
        `out of range ${s.udp_out_of_range}, out of order ${s.udp_out_of_order}\n`) +
    `commands ${s.ws_commands}, malformed messages ${s.ws_malformed}, not applicable ${s.ws_ignored}` +
    (live.hello && live.hello.recording
      ? `\nrecording: ${s.recorded_trials} trials written` + (s.record_errors > 0 ? `, ${s.record_errors} not written (see the note)` : "")
      : "");
  const ri = document.getElementById("ref-input");
  if (document.activeElement !== ri && !ri.dataset.touched) ri.value = f.reference_m.toFixed(3);
}

// ---- commands ----
function setReference(x) { if (Number.isFinite(x)) send({ cmd: "set_reference", x_m: x }); }
function setHeightReference(z) { send({ cmd: "set_height_reference", z_m: z }); }
function currentHeightRef() {
  const f = live.frame;
  if (!f) return null;
  if (f.height_reference_m !== null) return f.height_reference_m;
  return f.state && f.state.z_m !== null ? Math.round(f.state.z_m * 100) / 100 : null;
}

document.addEventListener("keydown", (ev) => {
  if (ev.target && ["INPUT", "TEXTAREA"].includes(ev.target.tagName)) return;
  const f = live.frame;
  const ref = f ? f.reference_m : 0;
  const zr = currentHeightRef();
  const act = {
    ArrowLeft: () => setReference(Math.round((ref - 0.01) * 1000) / 1000),
    ArrowRight: () => setReference(Math.round((ref + 0.01) * 1000) / 1000),
    ArrowUp: () => zr !== null && setHeightReference(Math.round((zr + 0.01) * 1000) / 1000),
    ArrowDown: () => zr !== null && setHeightReference(Math.round((zr - 0.01) * 1000) / 1000),
    ",": () => send({ cmd: "push", direction: -1 }),
    ".": () => send({ cmd: "push", direction: 1 }),
    s: () => send({ cmd: "trial_start" }),
    v: () => send({ cmd: "mark_valid_start" }),
    e: () => send({ cmd: "trial_stop" }),
  }[ev.key];
  if (act) { act(); ev.preventDefault(); }
});

function on(id, event, fn) { const el = document.getElementById(id); if (el) el.addEventListener(event, fn); }
on("ref-form", "submit", (ev) => { ev.preventDefault(); const el = document.getElementById("ref-input"); delete el.dataset.touched; setReference(parseFloat(el.value)); });
on("ref-input", "input", (ev) => { ev.target.dataset.touched = "1"; });
on("zref-form", "submit", (ev) => { ev.preventDefault(); const z = parseFloat(document.getElementById("zref-input").value); if (Number.isFinite(z)) setHeightReference(z); });
on("zref-clear", "click", () => setHeightReference(null));
on("push-left", "click", () => send({ cmd: "push", direction: -1 }));
on("push-right", "click", () => send({ cmd: "push", direction: 1 }));
on("trial-start", "click", () => send({ cmd: "trial_start" }));
on("valid-start", "click", () => send({ cmd: "mark_valid_start" }));
on("trial-stop", "click", () => send({ cmd: "trial_stop" }));
on("reset-estimate", "click", () => { live.history = []; send({ cmd: "reset_estimate" }); });

function draw() {
  try {
    if (view === "subject") drawSubject();
    else if (view === "experimenter") { drawPhase(); drawHistory(); drawTables(); }
  } finally {
    requestAnimationFrame(draw);
  }
}

connect();
requestAnimationFrame(draw);
