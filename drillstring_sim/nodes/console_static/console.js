// The driller's console: live plots (uPlot, vendored) and operator controls over one
// WebSocket (/ws). The server checks every command; this page checks too, so an obvious
// mistake is refused before it is sent, and shows the server's answer either way.
"use strict";

const COLS = ["t", "table_speed", "bit_speed", "vd", "table_torque", "wob", "twist"];
const data = Object.fromEntries(COLS.map((c) => [c, []]));
let spanS = 180;
let socket = null;
let dirty = false;
// Counters the browser test reads (and a curious operator in the devtools console).
window.consoleStats = { updates: 0, samples: 0, replies: [], status: null };

const $ = (id) => document.getElementById(id);

function makePlot(el, title, yLabel, series) {
  const opts = {
    title, width: el.clientWidth || 800, height: 210,
    scales: { x: { time: false } },
    axes: [{ label: "t [s]" }, { label: yLabel, size: 70 }],
    series: [{ label: "t [s]" }, ...series.map(([label, stroke, dash]) => (
      { label, stroke, width: 1.5, dash: dash ? [6, 4] : undefined, spanGaps: false }))],
    legend: { live: false },
  };
  return new uPlot(opts, [[]].concat(series.map(() => [])), el);
}

const plots = {
  speed: [makePlot($("plot-speed"), "Table and bit speed", "rad/s",
                   [["table", "#1f77b4"], ["bit", "#d62728"], ["vd", "#2ca02c", true]]),
          ["table_speed", "bit_speed", "vd"]],
  torque: [makePlot($("plot-torque"), "Table torque (applied)", "kN·m",
                    [["table torque", "#8c564b"]]), ["table_torque"]],
  wob: [makePlot($("plot-wob"), "WOB (set-point; before one, the plant's)", "kN",
                 [["WOB", "#ff7f0e"]]), ["wob"]],
};
window.consolePlots = plots;  // for the browser test: the uPlot instances
const SCALE = { table_torque: 1e-3, wob: 1e-3 };

function append(update, replace) {
  if (replace) COLS.forEach((c) => { data[c] = []; });
  COLS.forEach((c) => { if (update[c]) data[c].push(...update[c]); });
  const t = data.t;
  if (t.length) {  // keep the last span_s seconds
    const cut = t[t.length - 1] - spanS;
    let i = 0;
    while (i < t.length && t[i] < cut) i++;
    if (i) COLS.forEach((c) => data[c].splice(0, i));
  }
  window.consoleStats.samples = data.t.length;
  dirty = true;
}

function redraw() {
  if (dirty) {
    dirty = false;
    for (const [plot, cols] of Object.values(plots)) {
      const k = (c) => SCALE[c] || 1;
      plot.setData([data.t, ...cols.map((c) => data[c].map((v) => v === null ? null : v * k(c)))]);
    }
  }
  requestAnimationFrame(redraw);
}

function fmt(x, digits, unit) {
  return x === null || x === undefined ? "–" : `${x.toFixed(digits)}${unit ? " " + unit : ""}`;
}

function showStatus(s) {
  window.consoleStats.status = s;
  $("clock").textContent = s.t === null ? "t = –" : `t = ${s.t.toFixed(2)} s`;
  const ssi = $("ssi");
  ssi.textContent = s.ssi_inf ? "∞" : fmt(s.ssi, 3);
  const big = ssi.parentElement;
  big.classList.toggle("alarm", s.ssi_inf || (s.ssi !== null && s.ssi >= 1));
  big.classList.toggle("warn", s.ssi !== null && s.ssi >= 0.5 && s.ssi < 1);
  $("ssi-note").textContent = s.ssi_note;
  $("mode").textContent = s.mode || "–";
  $("plant-wob").textContent = s.plant_wob === null ? "–" : fmt(s.plant_wob / 1e3, 1, "kN");
  $("enabled").textContent = s.enabled === null ? "–" : (s.enabled ? "on" : "off (open loop)");
  $("vd").textContent = fmt(s.vd, 2, "rad/s");
  $("plant-message").textContent = s.plant_message || "–";
}

function reply(ok, message) {
  const el = $("reply");
  el.className = "reply " + (ok ? "ok" : "error");
  el.textContent = message;
  window.consoleStats.replies.push({ ok, message });
}

function send(op, value) {
  if (!socket || socket.readyState !== WebSocket.OPEN) {
    reply(false, "not connected to the rig");
    return;
  }
  socket.send(JSON.stringify({ op, value }));
}

// WOB: slider and field stay in step; "Set WOB" sends the field, checked here first.
$("wob-slider").addEventListener("input", (e) => { $("wob-field").value = e.target.value; });
$("wob-field").addEventListener("input", (e) => {
  const v = Number(e.target.value);
  if (Number.isFinite(v)) $("wob-slider").value = String(v);
});
function setWob() {
  const text = $("wob-field").value.trim();
  const kn = Number(text);
  if (text === "" || !Number.isFinite(kn) || kn < 0) {
    reply(false, `WOB "${text}" kN refused: must be a finite number >= 0`);
    return;
  }
  send("set_wob", kn * 1e3);
}
$("wob-set").addEventListener("click", setWob);
$("wob-field").addEventListener("keydown", (e) => { if (e.key === "Enter") setWob(); });
$("ctrl-on").addEventListener("click", () => send("enable", true));
$("ctrl-off").addEventListener("click", () => send("enable", false));
for (let vd = 2; vd <= 12; vd += 1) {
  const o = document.createElement("option");
  o.value = String(vd); o.textContent = vd.toFixed(1);
  if (vd === 6) o.selected = true;
  $("vd-choice").appendChild(o);
}
$("vd-set").addEventListener("click", () => send("set_vd", Number($("vd-choice").value)));

function connect() {
  const link = $("link");
  socket = new WebSocket(`ws://${location.host}/ws`);
  socket.onopen = () => { link.textContent = "live"; link.className = "badge ok"; };
  socket.onclose = () => {
    link.textContent = "disconnected, retrying"; link.className = "badge bad";
    setTimeout(connect, 1000);
  };
  socket.onmessage = (ev) => {
    const m = JSON.parse(ev.data);
    window.consoleStats.updates++;
    if (m.type === "history") { spanS = m.span_s || spanS; append(m, true); }
    else if (m.type === "samples") append(m, false);
    else if (m.type === "reset") append({}, true);
    else if (m.type === "status") showStatus(m);
    else if (m.type === "reply") reply(m.ok, m.message);
  };
}

window.addEventListener("resize", () => {
  for (const [plot] of Object.values(plots)) {
    plot.setSize({ width: plot.root.parentElement.clientWidth, height: 210 });
  }
});
connect();
requestAnimationFrame(redraw);
