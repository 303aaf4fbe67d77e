// helipad console's cameras, in a worker: each camera's MJPEG read with fetch, each part's
// own JPEG decoded (createImageBitmap) and drawn on the page's canvas (handed over as an
// OffscreenCanvas) with what the vision found on that very frame (its X-Overlay header):
// what gcs.web.overlay.render_jpeg draws in the daemon for a snapshot. Only the newest part
// is decoded; a stream that falls behind is opened again (it starts at the newest frame).
"use strict";

const fmt = (v, d = 2) => (v === null || v === undefined ? "–" : Number(v).toFixed(d));
const cams = {}; // camera name -> its canvas and the stream reading it
let visible = true; // the page is shown (a hidden one's frames are not decoded)

onmessage = (ev) => {
  const m = ev.data;
  if (m.type === "open") {
    cams[m.name] = { name: m.name, canvas: m.canvas, url: m.url, run: 0, busy: false, next: null,
      least: Infinity, behind: 0, frames: 0, abort: () => {} };
    watchCamera(cams[m.name]);
  } else if (m.type === "reload") { // the server is back (a new daemon: a new clock too)
    for (const cam of Object.values(cams)) { cam.abort(); cam.least = Infinity; watchCamera(cam); }
  } else if (m.type === "visible") {
    visible = m.visible;
  } else if (m.type === "pixels") {
    const cam = cams[m.name];
    if (!cam || !cam.frames) { postMessage({ type: "pixels", id: m.id, pixels: null }); return; }
    const { width, height } = cam.canvas;
    const data = cam.canvas.getContext("2d").getImageData(0, 0, width, height).data;
    postMessage({ type: "pixels", id: m.id, pixels: { width, height, frames: cam.frames, data } }, [data.buffer]);
  }
};

const CAM = {
  grid: "rgb(200,200,200)", cell: "rgb(255,200,0)", pad: "rgb(0,255,0)", fiducial: "rgb(0,128,255)",
  centre: "rgb(255,0,0)", inUse: "rgb(0,220,0)", standby: "rgb(160,160,160)",
  zones: { g: ["goal", "rgb(60,210,60)"], s: ["safe", "rgb(40,140,220)"], d: ["danger", "rgb(200,40,200)"] },
};
const ZONE_ALPHA = 0.22;
const BEHIND_S = 1.0; // a stream whose frames come this much later than they did: opened anew
async function watchCamera(cam) { // until the stream ends or is replaced; then again
  const run = ++cam.run;
  const ctl = new AbortController();
  cam.abort = () => ctl.abort();
  let first = true, again = 1000;
  const onPart = (jpeg, overlay, arrival) => {
    if (run !== cam.run) return;
    // the page's clock less the daemon's decode time: a constant plus how late the part is;
    // parts queued in the network (a page that fell behind) come later and later, and a new
    // connection starts at the newest frame: so catch up by opening the stream again
    const late = (performance.timeOrigin + performance.now()) / 1000 - arrival;
    if (first && late > cam.least + BEHIND_S) cam.least = late; // the clocks moved
    first = false;
    cam.least = Math.min(cam.least, late);
    cam.behind = late - cam.least;
    if (cam.behind > BEHIND_S) { again = 0; ctl.abort(); return; }
    if (visible) show(cam, jpeg, overlay, arrival); // a hidden page reads on, draws nothing
  };
  try {
    const r = await fetch(cam.url + "?n=" + Date.now(), { signal: ctl.signal, cache: "no-store" });
    if (r.ok) await readParts(r.body.getReader(), onPart);
  } catch (e) { /* the server went away, or the stream fell behind: again below */ }
  if (run === cam.run) setTimeout(() => { if (run === cam.run) watchCamera(cam); }, again);
}
async function readParts(reader, onPart) { // multipart/x-mixed-replace: each part's JPEG, overlay, arrival
  const latin1 = new TextDecoder("latin1");
  let buf = new Uint8Array(1 << 20), len = 0;
  const headEnd = () => { // the index after the first CR LF CR LF, or -1
    for (let i = buf.indexOf(13); i >= 0 && i + 3 < len; i = buf.indexOf(13, i + 1)) {
      if (buf[i + 1] === 10 && buf[i + 2] === 13 && buf[i + 3] === 10) return i + 4;
    }
    return -1;
  };
  for (;;) {
    const { value, done } = await reader.read();
    if (done) return;
    if (len + value.length > buf.length) {
      const bigger = new Uint8Array(Math.max(buf.length * 2, len + value.length));
      bigger.set(buf.subarray(0, len)); buf = bigger;
    }
    buf.set(value, len); len += value.length;
    for (;;) {
      const body = headEnd();
      if (body < 0 || body > len) break;
      const head = latin1.decode(buf.subarray(0, body));
      const size = /Content-Length: *(\d+)/i.exec(head);
      if (!size) { buf.copyWithin(0, body, len); len -= body; continue; }
      const n = Number(size[1]);
      if (len < body + n) break;
      const overlay = /X-Overlay: *(.*)\r\n/i.exec(head);
      const arrival = /X-Frame-Arrival: *([0-9.]+)/i.exec(head);
      onPart(buf.slice(body, body + n), overlay ? JSON.parse(overlay[1]) : null, arrival ? Number(arrival[1]) : NaN);
      buf.copyWithin(0, body + n, len); len -= body + n;
    }
  }
}
async function show(cam, jpeg, overlay, arrival) { // the newest part only: one decoded at a time
  cam.next = [jpeg, overlay, arrival];
  if (cam.busy) return;
  cam.busy = true;
  try {
    while (cam.next) {
      const [bytes, o, at] = cam.next; cam.next = null;
      try {
        const bitmap = await createImageBitmap(new Blob([bytes], { type: "image/jpeg" }));
        drawFrame(cam.canvas, bitmap, o);
        bitmap.close();
        cam.frames += 1;
        postMessage({ type: "frame", name: cam.name, frames: cam.frames, arrival: at }); // drawn
      } catch (e) { /* a part that does not decode: the next one may */ }
    }
  } finally { cam.busy = false; }
}
function polygon(g, pts) {
  g.beginPath(); pts.forEach(([x, y], i) => (i ? g.lineTo(x, y) : g.moveTo(x, y))); g.closePath(); g.stroke();
}
function drawFrame(canvas, bitmap, o) { // what gcs.web.overlay.render_jpeg draws, in the page
  const w = bitmap.width, h = bitmap.height;
  if (canvas.width !== w || canvas.height !== h) { canvas.width = w; canvas.height = h; }
  const g = canvas.getContext("2d");
  g.drawImage(bitmap, 0, 0);
  if (!o) return;
  const sx = w / (o.width || w), sy = h / (o.height || h); // the overlay's pixels to the frame's
  const n = o.grid, cx = (c) => Math.round((c * w) / n), cy = (r) => Math.round((r * h) / n);
  const scale = Math.min(1, w / 900);
  if (o.zones) { // the policy's zones, shaded; the grid; the pad's cell
    g.globalAlpha = ZONE_ALPHA;
    for (let k = 0; k < n * n; k++) {
      const row = Math.floor(k / n), col = k % n;
      g.fillStyle = CAM.zones[o.zones[k]][1];
      g.fillRect(cx(col), cy(row), cx(col + 1) - cx(col), cy(row + 1) - cy(row));
    }
    g.globalAlpha = 1;
    g.strokeStyle = CAM.grid; g.lineWidth = 1; g.beginPath();
    for (let i = 1; i < n; i++) {
      g.moveTo(cx(i) + 0.5, 0); g.lineTo(cx(i) + 0.5, h);
      g.moveTo(0, cy(i) + 0.5); g.lineTo(w, cy(i) + 0.5);
    }
    g.stroke();
    if (o.cell !== null && o.cell >= 1 && o.cell <= n * n) {
      const row = Math.floor((o.cell - 1) / n), col = (o.cell - 1) % n;
      g.strokeStyle = CAM.cell; g.lineWidth = 2;
      g.strokeRect(cx(col) + 1, cy(row) + 1, cx(col + 1) - cx(col) - 2, cy(row + 1) - cy(row) - 2);
    }
  }
  g.font = "13px sans-serif"; g.textBaseline = "alphabetic";
  const p = o.pad;
  if (p) { // the pad: its fiducials, its outline, its centre; ids, confidence and distance
    const at = ([x, y]) => [x * sx, y * sy];
    g.strokeStyle = CAM.fiducial; g.lineWidth = 1;
    for (const f of p.fiducials) polygon(g, f.map(at));
    g.strokeStyle = CAM.pad; g.lineWidth = 2; polygon(g, p.corners.map(at));
    const [x, y] = at(p.centre);
    g.strokeStyle = CAM.centre; g.lineWidth = 2; g.beginPath();
    g.moveTo(x - 6, y); g.lineTo(x + 6, y); g.moveTo(x, y - 6); g.lineTo(x, y + 6); g.stroke();
    g.fillStyle = CAM.pad;
    g.fillText(`ids [${p.ids.join(", ")}] conf ${fmt(p.confidence)}` + (p.distance_m === null ? "" : ` d ${fmt(p.distance_m)} m`), 4, 16);
  } else if (o.looked) {
    g.fillStyle = CAM.centre; g.fillText("no pad", 4, 16);
  }
  let px = Math.max(9, Math.round(26 * scale));
  g.font = `${px}px sans-serif`;
  while (px > 8 && g.measureText(o.label).width > w - 8) g.font = `${--px}px sans-serif`;
  const bar = Math.round(px * 1.6);
  if (o.zones) { // the legend, bottom right, just above the bar
    const lp = Math.max(9, Math.round(px * 0.8));
    g.font = `${lp}px sans-serif`;
    let x = w - 4; const y = h - bar - 4, size = lp;
    for (const key of ["d", "s", "g"]) {
      const [name, colour] = CAM.zones[key];
      const tw = g.measureText(name).width;
      x -= tw;
      g.fillStyle = "#000"; g.fillRect(x - 2, y - size - 1, tw + 4, size + 4);
      g.fillStyle = "rgb(235,235,235)"; g.fillText(name, x, y);
      x -= size + 3;
      g.fillStyle = "#000"; g.fillRect(x - 1, y - size - 1, size + 2, size + 4);
      g.fillStyle = colour; g.fillRect(x, y - size, size, size + 1);
      x -= 8;
    }
    g.font = `${px}px sans-serif`;
  }
  g.fillStyle = "#000"; g.fillRect(0, h - bar, w, bar);
  g.fillStyle = o.in_use ? CAM.inUse : CAM.standby;
  g.fillText(o.label, 4, h - Math.round(bar * 0.3));
}
