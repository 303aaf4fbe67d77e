// The fleet: every vehicle its broker knows, refreshed every second.
"use strict";

const cell = (text) => Object.assign(document.createElement("td"), { textContent: text ?? "–" });

function row(v) {
  const s = v.state || {};
  const tr = document.createElement("tr");
  tr.id = "vehicle-" + v.vehicle_id;
  tr.dataset.online = String(v.online);
  const link = document.createElement("td");
  if (v.console_url) link.append(Object.assign(document.createElement("a"), { href: v.console_url, textContent: "open", target: "_blank" }));
  else link.textContent = "–";
  const alerts = v.alerts.map((a) => a.message || a.event).join("; ");
  tr.append(cell(v.vehicle_id), cell(v.online ? "online" : "offline" + (v.status && v.status.reason ? " (" + v.status.reason + ")" : "")),
    cell(s.phase), cell(s.authority), cell(s.mode), cell((s.failsafes || []).join(", ") || "none"),
    cell(alerts || "none"), cell(v.seen_s_ago === null ? "–" : v.seen_s_ago + " s ago"), link);
  return tr;
}

async function refresh() {
  try {
    const r = await fetch("/api/v1/fleet");
    const f = await r.json();
    document.getElementById("broker").textContent = f.broker;
    const conn = document.getElementById("conn");
    conn.textContent = f.connected ? "broker connected" : "broker not connected" + (f.last_error ? ": " + f.last_error : "");
    conn.dataset.state = f.connected ? "up" : "down";
    document.getElementById("count").textContent = f.vehicles.length;
    document.querySelector("#fleet tbody").replaceChildren(...f.vehicles.map(row));
  } catch (e) {
    const conn = document.getElementById("conn");
    conn.textContent = "console not answering"; conn.dataset.state = "down";
  }
}
refresh();
setInterval(refresh, 1000);
