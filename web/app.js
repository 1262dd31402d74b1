// Meniscus web page: submit jobs, watch them live over the WebSocket, replay finished ones.
// No build step; uPlot is vendored in /web/uPlot.iife.min.js.
"use strict";

const $ = (id) => document.getElementById(id);
const state = {
  presets: [], jobId: null, ws: null, meta: null, frame: null, diags: [],
  frames: [], finished: false, framesDrawn: 0, anglePlot: null, diagPlot: null, report: null,
};
window.meniscus = state; // for the browser test and for curious users

// ---------- HTTP ----------
function headers(json) {
  const h = {};
  const t = $("token").value.trim();
  if (t) h["Authorization"] = "Bearer " + t;
  if (json) h["Content-Type"] = "application/json";
  return h;
}
async function api(path, opts = {}) {
  const r = await fetch(path, { ...opts, headers: { ...headers(!!opts.body), ...(opts.headers || {}) } });
  const ct = r.headers.get("content-type") || "";
  const body = ct.includes("json") ? await r.json() : await r.arrayBuffer();
  if (!r.ok) {
    const msg = body && body.error ? body.error + (body.field ? " (" + body.field + ")" : "") : r.statusText;
    throw new Error(r.status + ": " + msg);
  }
  return body;
}

// ---------- frames (layout in api/frames.md) ----------
function decodeFrame(buf) {
  const dv = new DataView(buf);
  const magic = String.fromCharCode(dv.getUint8(0), dv.getUint8(1), dv.getUint8(2), dv.getUint8(3));
  if (magic !== "MNFR") throw new Error("not a frame");
  const flags = dv.getUint16(6, true);
  const index = dv.getUint32(8, true), n = dv.getUint32(12, true);
  const step = Number(dv.getBigUint64(16, true)), time = dv.getFloat64(24, true);
  const nf = dv.getUint32(32, true);
  let off = 40;
  const descs = [];
  for (let i = 0; i < nf; i++) {
    let name = "";
    for (let k = 0; k < 12; k++) { const c = dv.getUint8(off + k); if (c) name += String.fromCharCode(c); }
    descs.push({ name, components: dv.getUint32(off + 12, true) });
    off += 16;
  }
  const positions = new Float32Array(buf, off, 2 * n); off += 8 * n;
  const fields = {};
  for (const d of descs) { fields[d.name] = { components: d.components, values: new Float32Array(buf, off, d.components * n) }; off += 4 * d.components * n; }
  const phase = flags & 1 ? new Uint8Array(buf, off, n) : null;
  return { index, n, step, time, positions, fields, phase };
}

// ---------- drawing ----------
const STOPS = [[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98], [253, 231, 37]]; // viridis
const PHASES = ["#3b82f6", "#f97316", "#10b981", "#a855f7", "#ef4444"];
function ramp(t) {
  t = Math.min(1, Math.max(0, t)) * (STOPS.length - 1);
  const i = Math.min(STOPS.length - 2, Math.floor(t)), f = t - i;
  const c = STOPS[i].map((a, k) => Math.round(a + f * (STOPS[i + 1][k] - a)));
  return `rgb(${c[0]},${c[1]},${c[2]})`;
}
function legend(lo, hi, text) {
  $("legend-lo").textContent = lo; $("legend-hi").textContent = hi;
  $("legend-bar").style.background = text || `linear-gradient(to right, ${STOPS.map((_, i) => ramp(i / (STOPS.length - 1))).join(",")})`;
}
function draw() {
  const cv = $("particles"), ctx = cv.getContext("2d");
  ctx.fillStyle = "#ffffff"; ctx.fillRect(0, 0, cv.width, cv.height);
  const m = state.meta, f = state.frame;
  if (!m || !m.domain) return;
  const [x0, y0] = m.domain.min, [x1, y1] = m.domain.max;
  const pad = 14, s = Math.min((cv.width - 2 * pad) / (x1 - x0), (cv.height - 2 * pad) / (y1 - y0));
  const ox = (cv.width - s * (x1 - x0)) / 2, oy = (cv.height - s * (y1 - y0)) / 2;
  const X = (x) => ox + (x - x0) * s, Y = (y) => cv.height - oy - (y - y0) * s;
  ctx.strokeStyle = "#cbd5e1"; ctx.lineWidth = 1; ctx.setLineDash([4, 4]);
  ctx.strokeRect(X(x0), Y(y1), s * (x1 - x0), s * (y1 - y0)); ctx.setLineDash([]);
  // Walls, with their contact angles.
  ctx.strokeStyle = "#334155"; ctx.lineWidth = 4; ctx.fillStyle = "#334155"; ctx.font = "11px sans-serif";
  for (const w of m.walls || []) {
    const seg = { x_min: [x0, y0, x0, y1], x_max: [x1, y0, x1, y1], y_min: [x0, y0, x1, y0], y_max: [x0, y1, x1, y1] }[w.side];
    if (!seg) continue;
    ctx.beginPath(); ctx.moveTo(X(seg[0]), Y(seg[1])); ctx.lineTo(X(seg[2]), Y(seg[3])); ctx.stroke();
    if (w.contact_angle_deg != null) ctx.fillText(`${w.side}: ${w.contact_angle_deg}°`, X((seg[0] + seg[2]) / 2) - 20, Y((seg[1] + seg[3]) / 2) + (w.side === "y_min" ? 12 : -4));
  }
  if (!f) return;
  const mode = $("colour").value;
  let val = null, lo = 0, hi = 1;
  if (mode === "pressure" && f.fields.pressure) val = f.fields.pressure.values;
  if (mode === "level_set" && f.fields.level_set) val = f.fields.level_set.values;
  if (mode === "speed" && f.fields.velocity) {
    const v = f.fields.velocity.values; val = new Float32Array(f.n);
    for (let i = 0; i < f.n; i++) val[i] = Math.hypot(v[2 * i], v[2 * i + 1]);
  }
  if (val) {
    lo = Infinity; hi = -Infinity;
    for (const x of val) { if (x < lo) lo = x; if (x > hi) hi = x; }
    if (!(hi > lo)) hi = lo + 1e-30;
    legend(lo.toPrecision(3), hi.toPrecision(3));
  } else {
    const names = (m.phases || []).map((p, i) => `<b style="color:${PHASES[i % PHASES.length]}">${p.name}</b>`).join(" ");
    $("legend-lo").innerHTML = names; $("legend-hi").textContent = ""; $("legend-bar").style.background = "none";
  }
  const r = Math.max(1.5, 0.45 * (m.spacing || 0) * s);
  for (let i = 0; i < f.n; i++) {
    ctx.fillStyle = val ? ramp((val[i] - lo) / (hi - lo)) : PHASES[(f.phase ? f.phase[i] : 0) % PHASES.length];
    ctx.beginPath(); ctx.arc(X(f.positions[2 * i]), Y(f.positions[2 * i + 1]), r, 0, 2 * Math.PI); ctx.fill();
  }
  state.framesDrawn++;
  $("frame-info").textContent = `frame ${f.index} · step ${f.step} · t = ${f.time.toPrecision(4)} s · ${f.n} particles`;
}

// ---------- plots ----------
const fmt = (u, vals) => vals.map((v) => (v == null ? "" : Math.abs(v) >= 1e4 || (Math.abs(v) < 1e-2 && v !== 0) ? v.toExponential(1) : String(+v.toPrecision(3))));
function plotWidth() { return Math.max(300, Math.min(760, $("view-panel").clientWidth - 40)); }
function makePlots() {
  for (const p of [state.anglePlot, state.diagPlot]) if (p) p.destroy();
  $("plot-angles").innerHTML = ""; $("plot-diag").innerHTML = "";
  const w = plotWidth();
  state.anglePlot = new uPlot({
    // At least a 2 degree window: an equilibrium angle steady to 1e-7 deg would otherwise get a
    // 1e-7 wide axis.
    width: w, height: 200, scales: { x: { time: false }, y: { range: (u, lo, hi) => (lo == null || hi == null || !isFinite(lo) || !isFinite(hi)) ? [0, 180] : [Math.min(lo, (lo + hi) / 2 - 1) - 0.05 * (hi - lo), Math.max(hi, (lo + hi) / 2 + 1) + 0.05 * (hi - lo)] } },
    series: [{ label: "t (s)" }, { label: "left", stroke: "#2563eb", width: 2 }, { label: "right", stroke: "#dc2626", width: 2 }, { label: "target", stroke: "#6b7280", dash: [6, 4], width: 1.5 }],
    axes: [{ values: fmt }, { label: "degrees", values: fmt }],
  }, [[], [], [], []], $("plot-angles"));
  const key = $("diag-key").value || "kinetic_energy";
  state.diagPlot = new uPlot({
    width: w, height: 200, scales: { x: { time: false } },
    series: [{ label: "t (s)" }, { label: key, stroke: "#059669", width: 2, points: { show: true, size: 4 } }],
    axes: [{ values: fmt }, { size: 70, values: fmt }],
  }, [[], []], $("plot-diag"));
}
function findKey(rec, side) {
  // Under gravity the fitted exact profile's angle (drop-shape analysis), else the circle fit's.
  const p = `contact_angle_profile_${side}`;
  if (rec[p] != null) return p;
  return Object.keys(rec).find((k) => /contact_angle/.test(k) && k.includes(side));
}
let plotQueued = false;
function updatePlots() {
  if (plotQueued) return;
  plotQueued = true;
  requestAnimationFrame(() => {
    plotQueued = false;
    const d = state.diags;
    $("diag-count").textContent = `${d.length} records`;
    if (!d.length || !state.diagPlot) return;
    const keys = Object.keys(d[d.length - 1]).filter((k) => !["type", "index", "time"].includes(k));
    const sel = $("diag-key");
    if (sel.options.length !== keys.length) {
      const cur = sel.value || "kinetic_energy";
      sel.innerHTML = keys.map((k) => `<option${k === cur ? " selected" : ""}>${k}</option>`).join("");
      if (!keys.includes(cur)) sel.value = keys[0];
    }
    const t = d.map((r) => r.time);
    const key = sel.value;
    if (state.diagPlot.series[1].label !== key) { makePlots(); }
    state.diagPlot.setData([t, d.map((r) => r[key] ?? null)]);
    const kl = findKey(d[d.length - 1], "left"), kr = findKey(d[d.length - 1], "right");
    const walls = (state.meta && state.meta.walls) || [];
    const tw = walls.find((w) => w.side === "y_min" && w.contact_angle_deg != null) || walls.find((w) => w.contact_angle_deg != null);
    const target = tw ? tw.contact_angle_deg : null;
    state.anglePlot.setData([t, d.map((r) => (kl ? r[kl] : null)), d.map((r) => (kr ? r[kr] : null)), t.map(() => target)]);
    $("angles-note").textContent = kl || kr ? "" : (target != null ? "target angle only: this engine version reports no measured contact angles yet" : "no walls with a contact angle in this scene");
  });
}

// ---------- jobs ----------
function closeStream() { if (state.ws) { state.ws.onclose = null; state.ws.close(); state.ws = null; } }
async function select(id) {
  closeStream();
  Object.assign(state, { jobId: id, meta: null, frame: null, diags: [], frames: [], finished: false });
  $("view-title").textContent = "job " + id;
  $("replay").disabled = true; $("replay").max = 0;
  makePlots(); draw(); renderJobs();
  let job;
  try { job = await api(`/api/v1/jobs/${id}`); } catch (e) { $("view-status").textContent = e.message; return; }
  setStatus(job.status);
  showWarnings(job);
  const finished = !["queued", "running"].includes(job.status);
  const proto = location.protocol === "https:" ? "wss" : "ws";
  const tok = $("token").value.trim();
  const q = new URLSearchParams();
  if (finished) q.set("frames", "false");
  if (tok) q.set("token", tok);
  const ws = new WebSocket(`${proto}://${location.host}/api/v1/jobs/${id}/stream?${q}`);
  ws.binaryType = "arraybuffer";
  state.ws = ws;
  ws.onmessage = (ev) => {
    if (state.jobId !== id) return;
    if (typeof ev.data !== "string") { state.frame = decodeFrame(ev.data); draw(); return; }
    const msg = JSON.parse(ev.data);
    if (msg.type === "meta") { state.meta = msg; draw(); }
    else if (msg.type === "diagnostics") { state.diags.push(msg); updatePlots(); }
    else if (msg.type === "status") {
      setStatus(msg.status); state.finished = true; loadFrames(id); refreshJobs();
      api(`/api/v1/jobs/${id}`).then((j) => { if (state.jobId === id) showWarnings(j); }).catch(() => {});
    }
  };
}
function setStatus(s) { const b = $("view-status"); b.textContent = s; b.className = "badge " + s; }
// The run summary's warnings (engine::quality): a completed run whose numbers are doubtful.
function showWarnings(job) {
  const b = $("view-warnings");
  const w = (job && job.summary && job.summary.warnings) || [];
  b.hidden = w.length === 0;
  b.textContent = w.length ? `${w.length} warning${w.length > 1 ? "s" : ""}: ${w.map((x) => x.code).join(", ")}` : "";
  b.title = w.map((x) => `${x.code} (t = ${x.time.toExponential(3)} s): ${x.message}`).join("\n\n");
}
async function loadFrames(id) {
  try {
    const list = await api(`/api/v1/jobs/${id}/frames`);
    if (state.jobId !== id) return;
    state.frames = list.frames;
    const r = $("replay");
    r.max = Math.max(0, list.frames.length - 1); r.value = r.max; r.disabled = list.frames.length === 0;
    if (list.frames.length) showStored(list.frames.length - 1);
  } catch (e) { $("frame-info").textContent = e.message; }
}
async function showStored(k) {
  const f = state.frames[k];
  if (!f) return;
  const buf = await api(`/api/v1/jobs/${state.jobId}/frames/${f.index}`);
  state.frame = decodeFrame(buf); draw();
}
let jobsCache = [];
function renderJobs() {
  const tb = $("jobs").querySelector("tbody");
  tb.innerHTML = "";
  for (const j of jobsCache) {
    const tr = document.createElement("tr");
    tr.dataset.id = j.id; if (j.id === state.jobId) tr.className = "selected";
    tr.innerHTML = `<td title="${j.id}">${j.name} <span class="muted">${j.id.slice(-6)}</span></td><td><span class="badge ${j.status}">${j.status}</span></td><td><progress max="1" value="${j.progress}"></progress></td><td></td>`;
    if (j.status === "queued" || j.status === "running") {
      const b = document.createElement("button"); b.textContent = "cancel"; b.className = "cancel";
      b.onclick = async (e) => { e.stopPropagation(); try { await api(`/api/v1/jobs/${j.id}`, { method: "DELETE" }); } catch (err) { alert(err.message); } refreshJobs(); };
      tr.lastChild.appendChild(b);
    }
    tr.onclick = () => select(j.id);
    tb.appendChild(tr);
  }
}
async function refreshJobs() {
  try { jobsCache = (await api("/api/v1/jobs?limit=25")).jobs; renderJobs(); } catch (e) { $("submit-msg").textContent = e.message; }
}

// ---------- submit ----------
function renderParams() {
  const p = state.presets.find((x) => x.name === $("preset").value);
  $("preset-desc").textContent = p ? p.description : "";
  $("params").innerHTML = "";
  for (const q of p ? p.params : []) {
    const l = document.createElement("label");
    l.innerHTML = `<span>${q.name}</span><input type="number" name="${q.name}" value="${q.default}" min="${q.min}" max="${q.max}" step="any"><small>${q.description} [${q.min}, ${q.max}]</small>`;
    $("params").appendChild(l);
  }
}
async function submit() {
  const msg = $("submit-msg");
  msg.className = "msg"; msg.textContent = "submitting...";
  let body;
  if (document.querySelector("input[name=mode]:checked").value === "preset") {
    const params = {};
    for (const i of $("params").querySelectorAll("input")) params[i.name] = Number(i.value);
    body = JSON.stringify({ preset: $("preset").value, params });
  } else {
    body = $("scene-text").value;
  }
  try {
    const r = await api("/api/v1/jobs", { method: "POST", body });
    // Select first (it sets the current job synchronously), then say so and refresh the list.
    select(r.id);
    msg.textContent = `queued ${r.id}`;
    await refreshJobs();
  } catch (e) { msg.className = "msg error"; msg.textContent = e.message; }
}

// ---------- validation report (GET /api/v1/report, written by `meniscus validate`) ----------
function esc(t) { return String(t).replace(/[&<>"]/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;" })[c]); }
function fmtErr(v) { return v == null ? "-" : (v >= 0 ? "+" : "") + v.toExponential(2); }
async function loadReport() {
  const meta = $("report-meta"), body = document.querySelector("#report-table tbody"), plots = $("report-plots");
  let rep;
  try { rep = await api("/api/v1/report"); } catch (e) {
    state.report = null;
    meta.textContent = "no validation report on this server (" + e.message + ")";
    body.innerHTML = ""; plots.innerHTML = "";
    return;
  }
  state.report = rep;
  meta.textContent = `measured ${rep.generated} on ${rep.machine.cpu} (${rep.machine.cores} cores), meniscus ${rep.version}, ` +
    `${rep.quick ? "quick" : "full"} case list, ${Math.round(rep.total_wall_seconds)} s in all; met = |error| <= target`;
  const rows = [];
  for (const c of rep.cases) {
    const m = c.metrics[0];
    if (!m) continue;
    const order = (c.orders.find((o) => o.metric === m.key) || {}).order;
    for (const r of c.runs) {
      const mr = r.metrics[0] || {};
      rows.push(`<tr class="${r.status === "completed" ? "" : "not-completed"}" data-case="${esc(c.id)}" title="${esc(r.reason || "")}">` +
        `<td>${esc(c.id)}</td><td>${esc(c.code)}</td><td>${esc(c.resolution_name)} = ${r.resolution}</td><td>${r.particles}</td><td>${r.steps}</td>` +
        `<td>${r.wall_seconds.toFixed(2)}</td><td>${r.cpu_seconds == null ? "-" : r.cpu_seconds.toFixed(2)}</td><td>${esc(r.status)}</td>` +
        `<td>${esc(m.key)} (${esc(m.unit)})</td><td>${fmtErr(mr.error)}</td><td>${m.target}</td>` +
        `<td class="${mr.met ? "met" : "miss"}">${mr.met ? "yes" : "no"}</td><td>${order == null ? "-" : order.toFixed(2)}</td></tr>`);
    }
  }
  body.innerHTML = rows.join("");
  // Plots through fetch (the bearer token goes in a header, which an <img src> cannot send).
  plots.innerHTML = "";
  for (const p of rep.plots || []) {
    try {
      const buf = await api("/api/v1/report/" + encodeURIComponent(p.file));
      const img = document.createElement("img");
      img.alt = p.title; img.title = p.title; img.dataset.file = p.file;
      img.src = URL.createObjectURL(new Blob([buf], { type: "image/svg+xml" }));
      plots.appendChild(img);
    } catch (e) { /* a plot missing from the directory: the table still shows */ }
  }
}

// ---------- start ----------
async function init() {
  $("token").value = localStorage.getItem("meniscus-token") || "";
  $("token").onchange = () => { localStorage.setItem("meniscus-token", $("token").value); refreshJobs(); };
  for (const r of document.querySelectorAll("input[name=mode]")) r.onchange = () => {
    const preset = document.querySelector("input[name=mode]:checked").value === "preset";
    $("preset-form").hidden = !preset; $("scene-form").hidden = preset;
  };
  $("preset").onchange = renderParams;
  $("submit").onclick = submit;
  $("colour").onchange = draw;
  $("diag-key").onchange = () => { makePlots(); updatePlots(); };
  $("replay").oninput = (e) => showStored(Number(e.target.value));
  makePlots(); draw();
  try {
    state.presets = (await api("/api/v1/presets")).presets;
    $("preset").innerHTML = state.presets.map((p) => `<option>${p.name}</option>`).join("");
    renderParams();
  } catch (e) { $("submit-msg").textContent = e.message; }
  refreshJobs();
  setInterval(refreshJobs, 1500);
  $("report-reload").onclick = loadReport;
  loadReport();
}
init();
