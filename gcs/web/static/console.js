// helipad console: one WebSocket for telemetry, events and status; MJPEG for the cameras
// (the camera's own JPEG, the overlay drawn here from each part's X-Overlay header);
// commands by POST with the commander token, each behind a confirmation.
"use strict";

const $ = (id) => document.getElementById(id);
const WINDOW_S = 60; // seconds of history in the plots
const fmt = (v, d = 2) => (v === null || v === undefined ? "–" : Number(v).toFixed(d));

// ---- the commander token: from #token=… (kept for this tab only) or typed in ----
const tokenInput = $("token");
(function takeToken() {
  const m = /(?:^|[#&])token=([^&]+)/.exec(location.hash);
  if (m) {
    sessionStorage.setItem("helipad-token", decodeURIComponent(m[1]));
    history.replaceState(null, "", location.pathname + location.search);
  }
  tokenInput.value = sessionStorage.getItem("helipad-token") || "";
  tokenInput.addEventListener("change", () => {
    sessionStorage.setItem("helipad-token", tokenInput.value.trim());
    refreshRole();
  });
})();
const authHeaders = () => {
  const t = tokenInput.value.trim();
  return t ? { Authorization: "Bearer " + t } : {};
};
async function refreshRole() {
  try {
    const r = await fetch("/api/v1/status", { headers: authHeaders() });
    if (r.ok) $("role").textContent = (await r.json()).role;
  } catch (e) { /* the socket reports the connection */ }
}

// ---- plots (uPlot) ----
const series = { t: [], alt: [], altHome: [], spDown: [], vf: [], vr: [], vd: [], spf: [], spr: [] };
const deviation = { t: [], zone: [] }; // the whole flight: the deviation graph grows
const DEVIATION_MAX = 20000;
function makePlot(el, title, names, colours, extra = {}) {
  const opts = {
    title, width: el.clientWidth || 400, height: 220,
    scales: { x: { time: false }, ...(extra.scales || {}) },
    axes: [{ label: "t, s" }, extra.yAxis || {}],
    series: [{ label: "t" }, ...names.map((n, i) => ({ label: n, stroke: colours[i], width: 1.5, ...(extra.series || {}) }))],
  };
  return new uPlot(opts, [[], ...names.map(() => [])], el);
}
const altPlot = makePlot($("plot-alt"), "altitude, m (setpoint: down m/s)",
  ["above ground", "above home", "setpoint down"], ["#1f77b4", "#17becf", "#d62728"]);
const velPlot = makePlot($("plot-vel"), "velocity and setpoint, m/s",
  ["forward", "right", "down", "sp forward", "sp right"],
  ["#1f77b4", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b"]);
const ZONES = ["goal", "safe", "danger", "lost"];
const devPlot = makePlot($("plot-dev"), "deviation from the pad (the helipad deviation graph)",
  ["zone"], ["#d62728"], {
    scales: { y: { range: [-0.2, 3.2] } },
    yAxis: { size: 64, values: (u, ticks) => ticks.map((v) => ZONES[v] ?? ""), splits: () => [0, 1, 2, 3] },
    series: { paths: uPlot.paths.stepped({ align: 1 }) },
  });
const plots = [[altPlot, "plot-alt"], [velPlot, "plot-vel"], [devPlot, "plot-dev"]];

// ---- the top-down view: uPlot's facet mode (each series its own east/north points), the
// same metres on both axes; north up, east right, from the take-off point ----
const TRAIL_MAX = 300; // positions kept: the last minute, five a second
const TRAIL_PERIOD_S = 0.2;
const trail = { e: [], n: [], t: -Infinity };
const overhead = { e: null, n: null, yaw: null, pad: null, fence: null };
const topEl = $("plot-top");
const topSize = () => { const w = topEl.clientWidth || 300; return { width: w, height: Math.min(w, 320) }; };
function topView(u) { // centre and half-spans (m) that fit everything at equal scale
  const es = [0, ...trail.e], ns = [0, ...trail.n];
  if (overhead.e !== null) { es.push(overhead.e); ns.push(overhead.n); }
  if (overhead.pad) { es.push(overhead.pad.east_m); ns.push(overhead.pad.north_m); }
  if (overhead.fence) { es.push(-overhead.fence, overhead.fence); ns.push(-overhead.fence, overhead.fence); }
  const lo = (a) => Math.min(...a), hi = (a) => Math.max(...a);
  const ce = (lo(es) + hi(es)) / 2, cn = (lo(ns) + hi(ns)) / 2;
  const half = Math.max(2, (hi(es) - lo(es)) / 2, (hi(ns) - lo(ns)) / 2) * 1.08;
  const ratio = u.bbox.width > 0 && u.bbox.height > 0 ? u.bbox.width / u.bbox.height : 1;
  return ratio >= 1 ? [ce, cn, half * ratio, half] : [ce, cn, half, half / ratio];
}
const topPlot = new uPlot({
  mode: 2, ...topSize(), legend: { live: false },
  scales: {
    x: { time: false, auto: false }, y: { auto: false }, // set from topView at each draw
  },
  axes: [{ label: "east, m" }, { label: "north, m" }],
  series: [
    {},
    { label: "trail", stroke: "#1f77b4", width: 2, points: { show: false } },
    { label: "geofence", stroke: "#d62728", width: 1.5, dash: [6, 4], points: { show: false } },
    { label: "vehicle (heading)", stroke: "#000", width: 2.5, points: { show: false } },
    { label: "pad", stroke: "#2ca02c", width: 2.5, points: { show: false } },
  ],
}, [null, [[], []], [[], []], [[], []], [[], []]], topEl);
plots.push([topPlot, "plot-top"]);
function addPosition(m) {
  if (m.north_m === null || m.east_m === null) return;
  overhead.e = m.east_m; overhead.n = m.north_m;
  if (m.yaw_rad !== undefined) overhead.yaw = m.yaw_rad;
  if (m.pad_estimate !== undefined) overhead.pad = m.pad_estimate && m.pad_estimate.north_m !== null ? m.pad_estimate : null;
  if (m.t_s === null || m.t_s < trail.t + TRAIL_PERIOD_S) return;
  trail.t = m.t_s; trail.e.push(m.east_m); trail.n.push(m.north_m);
  if (trail.e.length > TRAIL_MAX) { trail.e.shift(); trail.n.shift(); }
}
function fenceCircle(r) {
  const e = [], n = [];
  for (let i = 0; i <= 72; i++) { const a = (i / 72) * 2 * Math.PI; e.push(r * Math.sin(a)); n.push(r * Math.cos(a)); }
  return [e, n];
}
// a closed outline around (e, n), its corners at these angles (rad, clockwise from north)
function outline(e, n, size, angles) {
  const es = [], ns = [];
  for (const a of [...angles, angles[0]]) { es.push(e + size * Math.sin(a)); ns.push(n + size * Math.cos(a)); }
  return [es, ns];
}
function drawTop() {
  const size = topView(topPlot)[3] * 0.06; // markers a fixed share of the view
  let vehicle = [[], []];
  if (overhead.e !== null) { // a triangle pointing along the heading (yaw: 0 north, clockwise)
    const y = overhead.yaw;
    vehicle = y === null ? outline(overhead.e, overhead.n, size, [0, Math.PI / 2, Math.PI, 1.5 * Math.PI])
      : outline(overhead.e, overhead.n, size * 1.4, [y, y + 2.5, y - 2.5]);
  }
  const p = overhead.pad;
  const pad = p ? outline(p.east_m, p.north_m, size, [0.25, 0.75, 1.25, 1.75].map((k) => k * Math.PI)) : [[], []];
  const [ce, cn, he, hn] = topView(topPlot);
  topPlot.batch(() => {
    topPlot.setData([null, [trail.e.slice(), trail.n.slice()], overhead.fence ? fenceCircle(overhead.fence) : [[], []], vehicle, pad], false);
    topPlot.setScale("x", { min: ce - he, max: ce + he });
    topPlot.setScale("y", { min: cn - hn, max: cn + hn });
  });
}
window.addEventListener("resize", () => {
  for (const [p, id] of plots) p.setSize(id === "plot-top" ? topSize() : { width: $(id).clientWidth, height: 220 });
});
let plotDirty = false;
function addSample(m) {
  if (m.t_s === null) return;
  const sp = m.setpoint || {};
  const v = m.velocity || {};
  series.t.push(m.t_s); series.alt.push(m.altitude_m); series.altHome.push(m.altitude_home_m);
  series.spDown.push(sp.down_m_s ?? null); series.vf.push(v.forward_m_s); series.vr.push(v.right_m_s);
  series.vd.push(v.down_m_s); series.spf.push(sp.forward_m_s ?? null); series.spr.push(sp.right_m_s ?? null);
  while (series.t.length && series.t[0] < m.t_s - WINDOW_S) for (const k in series) series[k].shift();
  deviation.t.push(m.t_s); deviation.zone.push(m.deviation);
  addPosition(m);
  if (deviation.t.length > DEVIATION_MAX) { deviation.t.splice(0, 1); deviation.zone.splice(0, 1); }
  plotDirty = true;
}
setInterval(() => {
  if (!plotDirty) return;
  plotDirty = false;
  altPlot.setData([series.t, series.alt, series.altHome, series.spDown]);
  velPlot.setData([series.t, series.vf, series.vr, series.vd, series.spf, series.spr]);
  devPlot.setData([deviation.t, deviation.zone]);
  drawTop();
}, 200);

// ---- cameras: each camera's own JPEG from its MJPEG stream, drawn with what the vision found
// on that very frame (the part's X-Overlay header) by a worker (camera-worker.js) on a
// canvas handed over to it: the page's own thread does no camera work ----
const cameraWorker = new Worker("/static/camera-worker.js");
const pixelWaits = new Map();
let pixelAsks = 0;
cameraWorker.onmessage = (ev) => {
  const m = ev.data;
  if (m.type === "frame") { const c = $("cam-" + m.name); if (c) c.dataset.frames = String(m.frames); }
  else if (m.type === "pixels") { const done = pixelWaits.get(m.id); pixelWaits.delete(m.id); if (done) done(m.pixels); }
};
document.addEventListener("visibilitychange", () => cameraWorker.postMessage({ type: "visible", visible: !document.hidden }));
// a camera's picture as drawn (frame and overlay): {width, height, frames, data} or null
// before its first frame (for tests and tools)
function cameraPixels(name) {
  return new Promise((resolve) => {
    const id = ++pixelAsks;
    pixelWaits.set(id, resolve);
    cameraWorker.postMessage({ type: "pixels", name, id });
  });
}
function cameras(video) {
  const box = $("cameras");
  for (const name of Object.keys(video || {})) {
    if ($("cam-" + name)) continue;
    const fig = document.createElement("figure");
    const canvas = document.createElement("canvas");
    canvas.id = "cam-" + name; canvas.width = 640; canvas.height = 480;
    canvas.setAttribute("role", "img"); canvas.setAttribute("aria-label", name + " camera");
    canvas.dataset.frames = "0";
    const cap = document.createElement("figcaption");
    cap.innerHTML = name + ' <span id="fps-' + name + '"></span>';
    fig.append(canvas, cap); box.append(fig);
    const offscreen = canvas.transferControlToOffscreen();
    cameraWorker.postMessage({ type: "open", name, url: "/api/v1/cameras/" + name + ".mjpg", canvas: offscreen }, [offscreen]);
  }
}

// ---- the live state ----
function showTelemetry(m) {
  $("phase").textContent = m.phase; $("authority").textContent = m.authority; $("mode").textContent = m.mode;
  $("t-alt").textContent = fmt(m.altitude_m) + " m (home " + fmt(m.altitude_home_m) + " m)";
  $("t-pos").textContent = fmt(m.north_m) + " / " + fmt(m.east_m) + " m";
  const v = m.velocity || {}; const sp = m.setpoint;
  $("t-vel").textContent = [v.forward_m_s, v.right_m_s, v.down_m_s].map((x) => fmt(x)).join(" / ");
  $("t-sp").textContent = sp ? [sp.forward_m_s, sp.right_m_s, sp.down_m_s].map((x) => fmt(x)).join(" / ") : "not streaming";
  $("t-pad").textContent = m.pad ? `${m.pad.camera} u ${fmt(m.pad.u)} v ${fmt(m.pad.v)} conf ${fmt(m.pad.confidence)} cell ${m.cell}` : "not seen";
  const est = m.pad_estimate;
  $("t-pad-ne").textContent = est && est.north_m !== null ? `${fmt(est.north_m)} / ${fmt(est.east_m)} m (${fmt(est.age_s, 1)} s old)` : "not placed";
  $("t-cam").textContent = m.camera;
  $("t-bat").textContent = m.battery_fraction === null ? "–" : Math.round(m.battery_fraction * 100) + " %";
  $("t-seq").textContent = m.seq;
  addSample(m);
}
function showWaiting(s) { // before the autopilot answers: on what the daemon waits, how long
  const w = s.state === "connecting" ? s.connecting : null;
  $("waiting").hidden = !w;
  if (!w) return false;
  $("waiting").textContent = `Waiting for the autopilot on ${w.url}: ${fmt(w.waited_s, 0)} s of ${fmt(w.timeout_s, 0)} s, ` +
    "then the run ends. Commands are refused until it answers; the cameras show what the vision finds meanwhile.";
  $("phase").textContent = s.phase;
  $("t-link").textContent = "waiting for the autopilot on " + w.url;
  return true;
}
function showStatus(s) {
  $("supervisor").textContent = s.supervisor || "–";
  $("failsafes").textContent = (s.failsafes || []).join(", ") || "none";
  const l = s.link || {};
  if (!showWaiting(s)) $("t-link").textContent = (l.ok ? "ok" : "LOST") + `, ${l.autopilot || "?"} ${l.mode || ""}, telemetry ${fmt(l.telemetry_age_s, 2)} s old`;
  const parts = [];
  for (const [name, h] of Object.entries(s.video || {})) {
    parts.push(`${name} ${fmt(h.fps, 1)} fps ${h.connected ? "" : "DOWN"}`);
    const el = $("fps-" + name); if (el) el.textContent = `${fmt(h.fps, 1)} fps, ${fmt(h.staleness_s, 2)} s old`;
  }
  $("t-video").textContent = parts.join("; ");
  if (typeof s.geofence_radius_m === "number" && s.geofence_radius_m !== overhead.fence) { overhead.fence = s.geofence_radius_m; plotDirty = true; }
  cameras(s.video);
  const st = $("statustext"); st.replaceChildren();
  for (const e of (s.statustext || []).slice(-20).reverse()) st.append(logItem(e, true));
}
function logItem(e, bare = false) {
  const li = document.createElement("li");
  const t = document.createElement("span"); t.className = "t"; t.textContent = fmt(e.t_s, 1);
  li.append(t, document.createTextNode(bare ? e.message.replace(/^autopilot says: /, "") : e.kind + ": " + e.message));
  return li;
}
function showEvent(e) {
  const ol = $("events"); ol.prepend(logItem(e));
  while (ol.children.length > 200) ol.lastChild.remove();
}

let socket = null; let backoff = 500; let opened = 0;
function reloadCameras() { // the server is back: each camera's stream opened again now
  cameraWorker.postMessage({ type: "reload" });
}
function connect() {
  const ws = new WebSocket((location.protocol === "https:" ? "wss://" : "ws://") + location.host + "/api/v1/ws");
  socket = ws;
  ws.onopen = () => {
    backoff = 500; $("conn").textContent = "live"; $("conn").dataset.state = "up"; refreshRole();
    if (opened++ > 0) reloadCameras();
  };
  ws.onmessage = (ev) => {
    const m = JSON.parse(ev.data);
    if (m.type === "telemetry") showTelemetry(m);
    else if (m.type === "event") showEvent(m);
    else if (m.type === "status") showStatus(m);
    else if (m.type === "hello") {
      showStatus(m.status);
      for (const k in series) series[k].length = 0;
      deviation.t.length = 0; deviation.zone.length = 0;
      trail.e.length = 0; trail.n.length = 0; trail.t = -Infinity;
      for (const h of m.history || []) addSample(h);
      $("events").replaceChildren();
      for (const e of m.events) showEvent(e);
    }
  };
  ws.onclose = () => {
    $("conn").textContent = "reconnecting…"; $("conn").dataset.state = "down";
    setTimeout(connect, backoff); backoff = Math.min(backoff * 2, 5000);
  };
}
connect();

// ---- commands: confirm, POST, show the reply ----
const dialog = $("confirm");
let pending = null;
for (const b of document.querySelectorAll("button[data-cmd]")) {
  b.addEventListener("click", () => {
    pending = b.dataset.cmd;
    $("confirm-text").textContent = `Send "${pending}" to the vehicle?`;
    dialog.showModal();
  });
}
dialog.addEventListener("close", () => {
  if (dialog.returnValue === "ok" && pending) send(pending);
  pending = null;
});
async function send(name) {
  const reply = $("reply");
  const body = { id: crypto.randomUUID ? crypto.randomUUID() : String(Math.random()).slice(2), timestamp_s: Date.now() / 1000, ttl_s: 5 };
  reply.dataset.ok = ""; reply.textContent = name + "…";
  try {
    const r = await fetch("/api/v1/commands/" + name, {
      method: "POST", headers: { "Content-Type": "application/json", ...authHeaders() }, body: JSON.stringify(body),
    });
    const m = await r.json();
    reply.dataset.ok = String(m.ok);
    reply.textContent = `${m.command}: ${m.code}${m.message ? " – " + m.message : ""}`;
  } catch (e) {
    reply.dataset.ok = "false"; reply.textContent = name + ": no answer (" + e + ")";
  }
}
