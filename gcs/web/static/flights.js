// Past flights: each folder's summary, its report's plots, its logs to download.
"use strict";

const el = (tag, props = {}, ...children) => {
  const e = Object.assign(document.createElement(tag), props);
  e.append(...children);
  return e;
};
const fmt = (v, unit = "", d = 2) => (v === null || v === undefined ? "–" : (typeof v === "number" ? v.toFixed(d) : String(v)) + unit);

function verdict(s) {
  if (s.landed_on_pad) return "landed on the pad";
  if (s.landed) return "landed off the pad";
  if (s.error) return "did not fly: " + s.error;
  return s.complete === false ? "in progress or cut short" : "did not land";
}

async function load() {
  const r = await fetch("/api/v1/flights");
  const { flights } = await r.json();
  const box = document.getElementById("flights");
  document.getElementById("none").hidden = flights.length > 0;
  for (const f of flights) {
    const s = f.summary; const base = "/api/v1/flights/" + encodeURIComponent(f.name) + "/";
    const rows = [
      ["result", verdict(s)], ["touchdown error", fmt(s.touchdown_error_m, " m", 3)],
      ["flight time", fmt(s.flight_s, " s", 1)], ["final phase", fmt(s.final_phase)],
      ["reached / lost", `${fmt(s.reached, "", 0)} / ${fmt(s.lost, "", 0)}`],
      ["failsafes", (s.failsafes || []).join(", ") || "none"], ["started", fmt(s.started_utc)],
    ];
    const table = el("table", {}, ...rows.map(([k, v]) => el("tr", {}, el("th", { textContent: k }), el("td", { textContent: v }))));
    const files = el("p", { className: "downloads" }, ...f.files.map((x) => el("a", { href: base + x.name, textContent: `${x.name} (${Math.ceil(x.bytes / 1024)} kB)` })));
    const plots = el("div", { className: "thumbs" }, ...f.plots.map((p) => el("a", { href: base + p }, el("img", { src: base + p, alt: p, loading: "lazy" }))));
    box.append(el("section", { className: "panel flight", id: "flight-" + f.name }, el("h2", { textContent: f.name }), table, files, plots));
  }
}
load();
