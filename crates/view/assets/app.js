// touchdown view: the page. Everything it shows comes from the view's
// event stream (/api/events): `frame` per monitor ~40 times a second,
// `alerts` and `transient` when they change. Figures are the monitor's own.
"use strict";

const COLORS = ["#58a6ff", "#f778ba", "#3fb950", "#d2a8ff"];
const monitors = {}; // index -> per-monitor page state
let token = sessionStorage.getItem("touchdown-token") || "";
let frames = 0;
// For the browser test: when each monitor's trip banner was first shown.
window.__touchdown = { bannerShown: {}, fps: 0, frames: 0 };

const el = (tag, attrs = {}, ...kids) => {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === "class") e.className = v;
    else if (k === "text") e.textContent = v;
    else e.setAttribute(k, v);
  }
  for (const k of kids) e.append(k);
  return e;
};
const fmt = (v, d = 3) => (v === null || v === undefined || !isFinite(v) ? "-" : Number(v).toFixed(d));

function setMode() {
  const m = document.getElementById("mode");
  m.textContent = token ? "commands enabled" : "read-only";
  m.className = "pill" + (token ? " warn" : "");
  document.querySelectorAll("button.cmd").forEach((b) => (b.disabled = !token));
}

document.getElementById("token").value = token;
document.getElementById("token-set").addEventListener("click", () => {
  token = document.getElementById("token").value.trim();
  if (token) sessionStorage.setItem("touchdown-token", token);
  else sessionStorage.removeItem("touchdown-token");
  setMode();
});

const CONFIRM = {
  reset: "Reset the latched alarms and the trip? (Only those no longer above their setpoints clear.)",
  arm: "Arm the monitor (restarts the running Vvala)?",
  disarm: "Disarm the monitor? It will not trip while disarmed.",
  inhibit: "INHIBIT relevitate? Alarms are still evaluated, but the monitor will NOT raise relevitate.",
  uninhibit: "Lift the inhibit (relevitate is raised again on a trip)?",
};

async function command(i, name) {
  if (!window.confirm(`${monitors[i].label}: ${CONFIRM[name]}`)) return;
  const out = monitors[i].cmdOut;
  out.textContent = `${name}: sending...`;
  try {
    const r = await fetch("/api/command", {
      method: "POST",
      headers: { "content-type": "application/json", "x-touchdown-token": token },
      body: JSON.stringify({ monitor: i, command: name }),
    });
    const j = await r.json();
    out.textContent = j.ok ? j.reply : `${name} refused: ${j.error}`;
    out.className = j.ok ? "muted" : "pill bad";
    // The monitor keeps a trip whose vote still holds (a bearing above its
    // danger setpoint on a live feed): say so rather than let "accepted"
    // read as cleared.
    if (j.ok && name === "reset") {
      setTimeout(() => {
        if (monitors[i].tripped && out.textContent === j.reply) {
          out.textContent = `${j.reply}; the trip stands: the monitor still votes it`;
          out.className = "pill bad";
        }
      }, 500);
    }
  } catch (e) {
    out.textContent = `${name} failed: ${e}`;
    out.className = "pill bad";
  }
}

function trendChart(width, name, color) {
  const opts = {
    width, height: 170,
    legend: { show: true, live: false },
    scales: { x: { time: false }, y: { range: (u, min, max) => [0, Math.max(max * 1.1, 1)] } },
    axes: [
      { stroke: "#8b98a5", grid: { stroke: "#2d3a46" }, label: "s" },
      { stroke: "#8b98a5", grid: { stroke: "#2d3a46" }, label: "Vval 1/s", size: 55 },
    ],
    series: [
      { label: "t" },
      { label: `${name} Vval`, stroke: color, width: 2 },
      { label: "alert", stroke: "#d29922", dash: [6, 4], width: 1 },
      { label: "danger", stroke: "#f85149", dash: [6, 4], width: 1.5 },
      { label: "noise floor", stroke: "#8b98a5", dash: [2, 4], width: 1 },
    ],
  };
  return new uPlot(opts, [[], [], [], [], []], null);
}

function buildBearing(m, b, name) {
  const color = COLORS[b % COLORS.length];
  const id = `m${m.index}-b${b}`;
  const canvas = el("canvas", { class: "orbit", width: 240, height: 240, id: `${id}-orbit` });
  const vval = el("span", { class: "big", id: `${id}-vval`, text: "-" });
  const fill = el("div", { class: "fill" });
  const marks = { alert: el("div", { class: "mark alert" }), danger: el("div", { class: "mark danger" }), noise: el("div", { class: "mark noise" }) };
  const gauge = el("div", { class: "gauge", id: `${id}-gauge` }, fill, marks.noise, marks.alert, marks.danger);
  const scaleMax = el("span", { text: "" });
  const vvala = el("span", { id: `${id}-vvala`, text: "-" });
  const channel = el("span", { class: "pill", id: `${id}-channel`, text: "-" });
  const alarm = el("span", { class: "pill", id: `${id}-alarm`, text: "-" });
  const planeNote = el("div", { class: "muted" });
  const title = el("h3", {}, el("span", { text: name }), channel, alarm);
  const figures = el("div", { class: "figures" },
    el("div", {}, el("span", { class: "unit", text: "sliding Vval " }), vval, el("span", { class: "unit", text: " 1/s" })),
    gauge,
    el("div", { class: "scale" }, el("span", { text: "0" }), scaleMax),
    el("div", {}, el("span", { class: "unit", text: "Vvala since arming " }), vvala, el("span", { class: "unit", text: " 1/s" })),
    planeNote);
  const chartBox = el("div", {});
  const card = el("div", { class: "bearing", id: id }, title, el("div", { class: "row" }, canvas, figures), chartBox);
  m.bearingBox.append(card);
  const chart = trendChart(620, name, color);
  chartBox.append(chart.root);
  return { card, canvas, vval, fill, marks, scaleMax, vvala, channel, alarm, chart, planeNote, color, name };
}

function buildMonitor(i, label) {
  const sec = el("section", { class: "monitor", id: `m${i}` });
  const banner = el("div", { class: "banner", id: `m${i}-banner` });
  const head = el("h2", {}, el("span", { text: `monitor ${label}` }));
  const running = el("span", { class: "pill", id: `m${i}-running`, text: "-" });
  const feedPill = el("span", { class: "pill", id: `m${i}-feed`, text: "-" });
  const armed = el("span", { class: "pill", id: `m${i}-armed`, text: "-" });
  const inhibited = el("span", { class: "pill", id: `m${i}-inhibited`, text: "-" });
  head.append(running, feedPill, armed, inhibited);
  const feed = el("div", { class: "feed", id: `m${i}-counters` });
  const cmds = el("div", { class: "commands" });
  const cmdOut = el("span", { class: "muted", id: `m${i}-cmd-out` });
  for (const c of ["reset", "arm", "disarm", "inhibit", "uninhibit"]) {
    const b = el("button", { class: "cmd", id: `m${i}-${c}`, type: "button", text: c });
    b.addEventListener("click", () => command(i, c));
    cmds.append(b);
  }
  cmds.append(cmdOut);
  const firstOut = el("div", { id: `m${i}-first-out`, class: "muted" });
  const bearingBox = el("div", { class: "bearings" });
  const alarmBody = el("tbody", { id: `m${i}-alarms` });
  const alarms = el("div", { class: "alarms" },
    el("table", {}, el("thead", {}, el("tr", {}, ...["time", "sample t s", "bearing", "figure", "level", "what", "value 1/s", "setpoint 1/s", ""].map((h) => el("th", { text: h })))), alarmBody));
  const transient = el("div", { class: "transient", id: `m${i}-transient`, hidden: "" });
  sec.append(banner, head, feed, cmds, firstOut, bearingBox, el("h3", { text: "alarms" }), alarms, transient);
  document.getElementById("monitors").append(sec);
  monitors[i] = { index: i, label, sec, banner, running, feedPill, armed, inhibited, feed, cmdOut, firstOut, bearingBox, alarmBody, transient, bearings: [], tripped: false, pending: null };
  setMode();
}

function drawOrbit(canvas, xy, clearance, color, opts = {}) {
  const ctx = canvas.getContext("2d");
  const w = canvas.width, h = canvas.height, cx = w / 2, cy = h / 2;
  ctx.clearRect(0, 0, w, h);
  let r = clearance;
  if (!r) { r = 1; for (let k = 0; k < xy.length; k++) r = Math.max(r, Math.abs(xy[k] || 0)); r *= 1.1; }
  const s = (0.45 * Math.min(w, h)) / r;
  ctx.strokeStyle = "#2d3a46"; ctx.lineWidth = 1;
  ctx.beginPath(); ctx.moveTo(0, cy); ctx.lineTo(w, cy); ctx.moveTo(cx, 0); ctx.lineTo(cx, h); ctx.stroke();
  ctx.strokeStyle = clearance ? "#e6edf3" : "#8b98a5"; ctx.setLineDash(clearance ? [] : [4, 4]); ctx.lineWidth = 1.5;
  ctx.beginPath(); ctx.arc(cx, cy, r * s, 0, 2 * Math.PI); ctx.stroke(); ctx.setLineDash([]);
  ctx.fillStyle = "#8b98a5"; ctx.font = "11px sans-serif";
  ctx.fillText(clearance ? `clearance ${fmt(clearance, 0)} um` : `clearance unknown (scaled, ${fmt(r, 0)} um)`, 6, 14);
  const n = xy.length / 2;
  if (n < 2) return;
  ctx.strokeStyle = color; ctx.lineWidth = opts.width || 1.6;
  // Fading trail: the newest part opaque, the oldest nearly gone, drawn
  // as a few bands of one opacity each (one path per band: cheap enough
  // for every frame).
  const bands = opts.fade === false ? 1 : 12;
  for (let j = 0; j < bands; j++) {
    const k0 = Math.floor((j * (n - 1)) / bands), k1 = Math.floor(((j + 1) * (n - 1)) / bands);
    if (k1 <= k0) continue;
    ctx.globalAlpha = opts.fade === false ? 0.8 : 0.06 + 0.94 * ((j + 1) / bands);
    ctx.beginPath();
    ctx.moveTo(cx + xy[2 * k0] * s, cy - xy[2 * k0 + 1] * s);
    for (let k = k0 + 1; k <= k1; k++) ctx.lineTo(cx + xy[2 * k] * s, cy - xy[2 * k + 1] * s);
    ctx.stroke();
  }
  ctx.globalAlpha = 1;
  if (opts.fade !== false) {
    ctx.fillStyle = color; ctx.beginPath();
    ctx.arc(cx + xy[2 * n - 2] * s, cy - xy[2 * n - 1] * s, 3.5, 0, 2 * Math.PI); ctx.fill();
  }
  for (const mk of opts.marks || []) {
    ctx.fillStyle = mk.color; ctx.beginPath();
    ctx.arc(cx + mk.x * s, cy - mk.y * s, 5, 0, 2 * Math.PI); ctx.fill();
    ctx.fillText(mk.label, cx + mk.x * s + 7, cy - mk.y * s - 7);
  }
}

function pill(e, text, cls) { e.textContent = text; e.className = "pill " + cls; }

// The trip banner and the global one, from frame `f`: at once when a
// frame changes the trip state (before anything else is drawn), and
// with every draw.
function showTrip(m, f) {
  const st = f.state;
  const t = st.last_trip;
  if (st.tripped) {
    m.banner.textContent = t
      ? `TRIPPED${t.inhibited ? " (INHIBITED: relevitate NOT raised)" : ": RELEVITATE raised"} by ${t.bearing} ${t.figure} ${fmt(t.value, 1)} 1/s (setpoint ${fmt(t.setpoint, 1)}) at sample t = ${fmt(t.t_s, 4)} s`
      : "TRIPPED";
    m.banner.classList.add("shown");
    m.banner.classList.toggle("inhibited", !!(t && t.inhibited));
    m.sec.classList.add("tripped");
    if (!m.tripped) {
      m.tripped = true;
      const decided = t ? t.decided_ns : null;
      // Recorded at the next animation frame: when the banner is painted.
      requestAnimationFrame(() => {
        window.__touchdown.bannerShown[f.monitor] = { wall_ms: performance.timeOrigin + performance.now(), decided_ns: decided, frame_sent_wall_ms: f.sent_wall_ms, frame_recv_wall_ms: f.recv_wall_ms };
      });
    }
  } else {
    m.banner.classList.remove("shown");
    m.sec.classList.remove("tripped");
    if (m.tripped) delete window.__touchdown.bannerShown[f.monitor];
    m.tripped = false;
  }
  const gb = document.getElementById("global-banner");
  const trippedNames = Object.values(monitors).filter((x) => x.tripped).map((x) => x.label);
  gb.hidden = trippedNames.length === 0;
  gb.textContent = `TRIPPED: ${trippedNames.join(", ")}`;
}

function render(f, urgentNow = false) {
  const m = monitors[f.monitor];
  if (!m) return;
  const st = f.state, sp = f.setpoints, c = f.counters;
  // Bearings appear with the first status.
  for (let b = m.bearings.length; b < f.orbits.length; b++) m.bearings.push(buildBearing(m, b, f.orbits[b].name));
  pill(m.running, st.monitor_running ? `running, pid ${st.pid}` : (st.pid ? "monitor NOT RUNNING (stale status)" : "no monitor yet"), st.monitor_running ? "ok" : "bad");
  pill(m.feedPill, st.feed_ok ? "feed ok" : "FEED NOT OK", st.feed_ok ? "ok" : "bad");
  pill(m.armed, st.armed ? "armed" : "disarmed", st.armed ? "ok" : "warn");
  pill(m.inhibited, st.inhibited ? "INHIBITED" : "not inhibited", st.inhibited ? "warn" : "");
  // Counters and trends change with the status (a few times a second):
  // redrawn at most every 100 ms, so the orbits keep the frame rate.
  const now = performance.now();
  const slow = urgentNow || !(m.lastSlow > now - 100);
  if (slow) m.lastSlow = now;
  if (slow) {
  m.feed.innerHTML = "";
  const item = (k, v) => m.feed.append(el("span", {}, `${k} `, el("b", { text: v })));
  item("rate", `${fmt(c.measured_rate_hz, 1)} Hz`);
  item("samples", `${c.received ?? "-"}`);
  item("missing", `${c.missing ?? "-"}`);
  item("faulty", `${c.faults ?? "-"}`);
  item("alerts", `${c.alerts ?? "-"}`);
  item("dangers", `${c.dangers ?? "-"}`);
  item("trips", `${c.trips ?? "-"}`);
  item("resets", `${c.resets ?? "-"}`);
  item("feed losses", `${c.feed_losses ?? "-"}`);
  item("send->decision p50/p99", `${fmt(c.decision_p50_us, 1)} / ${fmt(c.decision_p99_us, 1)} us`);
  item("send->view", `${fmt(c.view_latency_ms, 2)} ms`);
  item("status age", `${fmt(st.status_age_ms, 0)} ms`);
  item("page", `${window.__touchdown.fps} frames/s`);
  }
  m.firstOut.textContent = st.first_out ? `first-out: ${st.first_out.bearing} ${st.first_out.figure} ${st.first_out.level}` : "first-out: none since reset";
  showTrip(m, f);
  // Bearings.
  f.orbits.forEach((o, b) => {
    const B = m.bearings[b];
    const sb = st.bearings[b] || {};
    drawOrbit(B.canvas, o.xy_um, o.clearance_um, B.color);
    B.planeNote.textContent = o.plane_from_config ? `plane ${o.plane}` : `plane ${o.plane} (assumed: give the view --config for the mapping and clearance)`;
    B.vval.textContent = fmt(sb.vval, 3);
    B.vvala.textContent = fmt(sb.vvala, 3);
    pill(B.channel, sb.channel_ok ? (sb.refusing ? "channel ok, refusing" : "channel ok") : "CHANNEL NOT OK", sb.channel_ok ? (sb.refusing ? "warn" : "ok") : "bad");
    pill(B.alarm, sb.alarm === "danger" ? "DANGER" : sb.alarm === "alert" ? "ALERT" : "no alarm", sb.alarm === "danger" ? "bad" : sb.alarm === "alert" ? "warn" : "");
    B.card.className = "bearing " + (sb.alarm === "none" ? "" : sb.alarm || "");
    const top = Math.max((sp.vval_danger || 0) * 1.5, sb.vval_max || 0, sb.vval || 0, 1);
    const pct = (v) => `${Math.max(0, Math.min(100, (100 * v) / top))}%`;
    B.fill.style.width = pct(sb.vval || 0);
    B.fill.className = "fill " + (sb.alarm === "none" ? "" : sb.alarm || "");
    for (const [k, v] of [["alert", sp.vval_alert], ["danger", sp.vval_danger], ["noise", sb.noise_floor]]) {
      B.marks[k].hidden = !(v > 0);
      B.marks[k].style.left = pct(v || 0);
    }
    B.scaleMax.textContent = `${fmt(top, 0)} 1/s`;
    if (slow) {
      const tt = f.trend.t_s, vv = f.trend.vval[b] || [];
      const cst = (v) => tt.map(() => (v === null || v === undefined ? null : v));
      B.chart.setData([tt, vv, cst(sp.vval_alert), cst(sp.vval_danger), cst(sb.noise_floor)]);
    }
  });
}

function renderAlerts(a) {
  const m = monitors[a.monitor];
  if (!m) return;
  m.alarmBody.innerHTML = "";
  for (const r of a.alerts) {
    const when = new Date(r.wall_ms).toISOString().slice(11, 23);
    const tr = el("tr", { class: (r.level !== "none" ? r.level : "") + (r.first_out ? " first" : "") },
      ...[when, fmt(r.t_s, 4), r.bearing, r.figure, r.level, r.kind, fmt(r.value, 2), fmt(r.setpoint, 1), r.first_out ? "FIRST-OUT" : ""].map((x) => el("td", { text: x })));
    m.alarmBody.append(tr);
  }
}

function renderTransient(msg) {
  const m = monitors[msg.monitor];
  const tr = msg.transient;
  if (!m || !tr) return;
  const box = m.transient;
  box.hidden = false;
  box.innerHTML = "";
  const title = `captured transient: trip at sample t = ${fmt(tr.trip.t_s, 4)} s by ${tr.trip.bearing} (${fmt(tr.trip.value, 1)} 1/s)` +
    (tr.relevitated_s !== null ? `, re-levitated ${fmt(tr.relevitated_s * 1e3, 1)} ms later` : ", no re-levitation seen") +
    (tr.complete ? "" : " (recording...)");
  box.append(el("h3", { text: title }));
  const links = el("div", { id: `m${msg.monitor}-captures` });
  if (tr.captures.length) {
    links.append("drop log: ");
    for (const c of tr.captures) links.append(el("a", { href: `/captures/${msg.monitor}/${encodeURIComponent(c)}`, text: c, download: c }), " ");
  } else {
    links.append(el("span", { class: "muted", text: tr.complete ? "drop log: none found in the monitor's capture folder (yet)" : "drop log: written by the monitor when the post-trigger span is in" }));
  }
  box.append(links);
  const row = el("div", { class: "row" });
  box.append(row);
  const iTrip = tr.t_s.findIndex((t) => t >= 0);
  const iRelev = tr.relevitated_s === null ? -1 : tr.t_s.findIndex((t) => t >= tr.relevitated_s);
  tr.orbits.forEach((o, b) => {
    const cv = el("canvas", { class: "orbit", width: 260, height: 260 });
    row.append(el("div", {}, el("div", { text: tr.names[b] || `bearing ${b}` }), cv));
    const marks = [];
    if (iTrip >= 0) marks.push({ x: o.xy_um[2 * iTrip], y: o.xy_um[2 * iTrip + 1], color: "#f85149", label: "trip" });
    if (iRelev >= 0) marks.push({ x: o.xy_um[2 * iRelev], y: o.xy_um[2 * iRelev + 1], color: "#3fb950", label: "re-levitation" });
    drawOrbit(cv, o.xy_um, o.clearance_um, COLORS[b % COLORS.length], { fade: false, width: 1, marks });
  });
  const series = [{ label: "t - trip s" }];
  const data = [tr.vval_t_s];
  tr.vval.forEach((v, b) => { series.push({ label: `${tr.names[b]} Vval`, stroke: COLORS[b % COLORS.length], width: 2 }); data.push(v); });
  const relev = tr.relevitated_s;
  const chart = new uPlot({
    width: 620, height: 240,
    scales: { x: { time: false } },
    axes: [
      { stroke: "#8b98a5", grid: { stroke: "#2d3a46" }, label: "s from the trip" },
      { stroke: "#8b98a5", grid: { stroke: "#2d3a46" }, label: "Vval 1/s (monitor status)", size: 55 },
    ],
    series,
    hooks: {
      draw: [(u) => {
        const ctx = u.ctx;
        for (const [x, color, label] of [[0, "#f85149", "trip"], [relev, "#3fb950", "re-levitation"]]) {
          if (x === null || x === undefined) continue;
          const px = u.valToPos(x, "x", true);
          ctx.save(); ctx.strokeStyle = color; ctx.lineWidth = 2; ctx.setLineDash([5, 3]);
          ctx.beginPath(); ctx.moveTo(px, u.bbox.top); ctx.lineTo(px, u.bbox.top + u.bbox.height); ctx.stroke();
          ctx.fillStyle = color; ctx.font = `${12 * devicePixelRatio}px sans-serif`; ctx.fillText(label, px + 4, u.bbox.top + 14 * devicePixelRatio);
          ctx.restore();
        }
      }],
    },
  }, data, null);
  row.append(el("div", {}, chart.root));
}

// Runs `fn` once after the next paint; a later call with the same key
// before then replaces it (the newest alarm list or transient wins).
const afterPaintQueue = new Map();
function afterPaint(key, fn) {
  const first = afterPaintQueue.size === 0;
  afterPaintQueue.set(key, fn);
  if (first) {
    requestAnimationFrame(() => setTimeout(() => {
      const fns = [...afterPaintQueue.values()];
      afterPaintQueue.clear();
      for (const g of fns) g();
    }, 0));
  }
}

function connect() {
  const es = new EventSource("/api/events");
  const conn = document.getElementById("conn");
  es.addEventListener("hello", (e) => {
    const h = JSON.parse(e.data);
    h.monitors.forEach((label, i) => { if (!monitors[i]) buildMonitor(i, label); });
    pill(conn, "live", "ok");
  });
  es.addEventListener("frame", (e) => {
    const recv = performance.timeOrigin + performance.now();
    const f = JSON.parse(e.data);
    frames++; window.__touchdown.frames++;
    const m = monitors[f.monitor];
    if (!m) return;
    // Draw at most once per animation frame; the newest frame wins. A
    // change of the trip state sets the banner at once, so the next paint
    // shows it; the rest of that frame is drawn with the next animation
    // frame, like any other.
    if (f.state.tripped !== m.tripped) {
      f.recv_wall_ms = recv;
      showTrip(m, f);
      m.urgent = true;
    }
    m.pending = f;
    if (!m.scheduled) {
      m.scheduled = true;
      requestAnimationFrame(() => {
        m.scheduled = false;
        if (m.pending) { render(m.pending, m.urgent); m.pending = null; m.urgent = false; }
      });
    }
  });
  // The alarm list and the transient are drawn after the next paint: a
  // trip's banner, which comes in the same burst, goes first.
  es.addEventListener("alerts", (e) => { const a = JSON.parse(e.data); afterPaint(`alerts-${a.monitor}`, () => renderAlerts(a)); });
  es.addEventListener("transient", (e) => { const t = JSON.parse(e.data); afterPaint(`transient-${t.monitor}`, () => renderTransient(t)); });
  es.onerror = () => pill(conn, "reconnecting", "bad");
}

setInterval(() => {
  window.__touchdown.fps = frames;
  document.getElementById("fps").textContent = `${frames} frames/s`;
  frames = 0;
}, 1000);
connect();
