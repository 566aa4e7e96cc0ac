// skewwind dashboard: renders the state pushed by the server over server-sent events (/events).
// No dependencies, no inline script (the server sends a strict Content-Security-Policy).
"use strict";
(function () {
  const $ = (id) => document.getElementById(id);
  const SVGNS = "http://www.w3.org/2000/svg";
  const LEVELS = { 0: "ok", 1: "warn", 2: "error", 3: "stale" };
  // What scripts and tests can read: last snapshot, event count, delays [ms].
  const probe = (window.__skewwind = { events: 0, snapshot: null, e2e_ms: [], push_ms: [], lastStamp: null });

  function num(x) {
    if (x === "inf") return Infinity;
    if (x === "-inf") return -Infinity;
    return typeof x === "number" ? x : null;
  }
  function fmt(x, digits) {
    const v = num(x);
    if (v === null) return "-";
    if (!isFinite(v)) return v > 0 ? "\u221e" : "-\u221e";
    return v.toFixed(digits === undefined ? 2 : digits);
  }
  function el(tag, attrs, text) {
    const e = tag.startsWith("svg:") ? document.createElementNS(SVGNS, tag.slice(4)) : document.createElement(tag);
    for (const k in attrs || {}) e.setAttribute(k, attrs[k]);
    if (text !== undefined) e.textContent = text;
    return e;
  }
  // stamps: wall-clock (epoch) seconds as UTC time of day, simulation seconds as "12.3 s"
  function fmtTime(t) {
    const v = num(t);
    if (v === null) return "-";
    if (v > 1e8) return new Date(v * 1000).toISOString().slice(11, 21) + "Z";
    return v.toFixed(1) + " s";
  }
  function setText(id, text) { const e = $(id); if (e.textContent !== text) e.textContent = text; }

  function arrow(dirFrom) {
    // points where the air goes (downwind), i.e. dirFrom + 180
    const s = el("svg:svg", { class: "arrow", viewBox: "-10 -10 20 20" });
    if (dirFrom === null) return s;
    const g = el("svg:g", { transform: "rotate(" + (dirFrom + 180) + ")" });
    g.appendChild(el("svg:path", { d: "M0,-8 L4,4 L0,1 L-4,4 Z", fill: "#1565c0" }));
    s.appendChild(g);
    return s;
  }

  function renderFlutter(f) {
    const g = $("flutter-gauge");
    const level = f ? (f.stale ? "stale" : LEVELS[f.level]) : "none";
    g.className = "gauge level-" + level;
    g.dataset.level = level;
    setText("flutter-level", f ? (f.stale ? "STALE (" + f.level_name + ")" : f.level_name) : "no status");
    setText("flutter-margin", f ? fmt(f.margin, 2) : "-");
    setText("flutter-U-mean", f ? fmt(f.U_mean_mps, 1) : "-");
    setText("flutter-U-cr", f ? fmt(f.U_cr_mps, 1) : "-");
    setText("flutter-direction", f ? fmt(f.direction_from_deg, 0) : "-");
    setText("flutter-f-cr", f ? fmt(f.f_cr_hz, 3) : "-");
    setText("flutter-damping", f ? fmt(f.critical_damping_ratio, 3) : "-");
    setText("flutter-applicable", f && f.applicable !== null ? String(f.applicable) : "-");
    setText("flutter-message", f ? f.message : "");
    let use = 0;
    if (f) {
      const u = num(f.U_mean_mps), c = num(f.U_cr_mps);
      if (u !== null && c !== null && c > 0) use = isFinite(c) ? Math.min(u / c, 1) : 0;
    }
    $("gauge-fill").style.width = (100 * use).toFixed(1) + "%";
  }

  // rows are created once per id and then updated in place (cheap at 10+ Hz with several pages open)
  function row(tb, id, names) {
    let tr = document.getElementById(id);
    if (!tr) {
      tr = el("tr", { id: id });
      for (const n of names) tr.appendChild(el("td", { class: n }));
      tb.appendChild(tr);
    }
    return tr;
  }
  function cell(tr, k, text) { const td = tr.cells[k]; if (td.textContent !== text) td.textContent = text; }
  function prune(tb, keep) { for (const tr of [...tb.rows]) if (!keep.has(tr.id)) tr.remove(); }

  const W_NAMES = ["w-id", "w-arrow", "w-speed", "w-dir", "w-umean", "w-meandir", "w-iu", "w-iv", "w-iw", "w-span"];
  function renderWind(wind) {
    const tb = $("wind-table").tBodies[0];
    const keep = new Set();
    for (const id of Object.keys(wind)) {
      const w = wind[id];
      const tr = row(tb, "wind-" + id, W_NAMES);
      keep.add(tr.id);
      tr.className = w.stale ? "stale" : "";
      const vals = [id, null, fmt(w.speed_mps, 2), fmt(w.direction_from_deg, 1), fmt(w.U_mean_mps, 2),
        fmt(w.mean_direction_from_deg, 1), fmt(w.I_u, 3), fmt(w.I_v, 3), fmt(w.I_w, 3), fmt(w.span_s, 0)];
      vals.forEach((v, k) => { if (k !== 1) cell(tr, k, v); });
      const d = num(w.direction_from_deg), key = d === null ? "" : d.toFixed(0);
      if (tr.cells[1].dataset.dir !== key) {
        tr.cells[1].dataset.dir = key;
        tr.cells[1].textContent = "";
        tr.cells[1].appendChild(arrow(d));
      }
    }
    prune(tb, keep);
  }

  const R_NAMES = ["r-id", "r-kind", "r-px", "r-py", "r-pz", "r-mx", "r-my", "r-mz", "r-unit"];
  function renderResponse(resp) {
    const tb = $("response-table").tBodies[0];
    const keep = new Set();
    for (const key of Object.keys(resp)) {
      const r = resp[key];
      const tr = row(tb, "resp-" + r.kind + "-" + r.id, R_NAMES);
      keep.add(tr.id);
      const p = r.predicted && r.predicted.std, m = r.measured && r.measured.std;
      const unit = r.kind === "gnss" ? "m" : "m/s\u00b2";
      const d = r.kind === "gnss" ? 3 : 4;
      [r.id, r.kind, p ? fmt(p[0], d) : "-", p ? fmt(p[1], d) : "-", p ? fmt(p[2], d) : "-",
        m ? fmt(m[0], d) : "-", m ? fmt(m[1], d) : "-", m ? fmt(m[2], d) : "-", unit].forEach((v, k) => cell(tr, k, v));
    }
    prune(tb, keep);
  }

  function xy(dirDeg, r) {
    const a = (dirDeg * Math.PI) / 180;
    return [r * Math.sin(a), -r * Math.cos(a)];
  }

  let polarKey = null;
  function renderPolar(p, windSpeed) {
    const key = JSON.stringify([p, windSpeed === null ? null : windSpeed.toFixed(2)]);
    if (key === polarKey) return;  // redraw only when the polar, the direction or the speed changed
    polarKey = key;
    const svg = $("polar");
    svg.textContent = "";
    const R = 110;
    let umax = 0;
    if (p) for (const x of p.U_cr_3d_mps.concat(p.U_cr_2d_mps)) { const v = num(x); if (v !== null && isFinite(v)) umax = Math.max(umax, v); }
    if (windSpeed !== null) umax = Math.max(umax, windSpeed);
    if (umax <= 0) umax = 100;
    const step = umax > 150 ? 50 : umax > 60 ? 20 : 10;
    const top = Math.ceil((umax * 1.05) / step) * step;
    svg.dataset.rmaxMps = String(top);
    for (let u = step; u <= top + 1e-9; u += step) {
      svg.appendChild(el("svg:circle", { class: "ring", r: (R * u) / top }));
      svg.appendChild(el("svg:text", { class: "lbl", x: 3, y: (-R * u) / top - 1, "text-anchor": "start" }, String(u)));
    }
    for (const [d, name] of [[0, "N"], [90, "E"], [180, "S"], [270, "W"]]) {
      const [x, y] = xy(d, R);
      svg.appendChild(el("svg:line", { class: "axis", x1: 0, y1: 0, x2: x, y2: y }));
      const [lx, ly] = xy(d, R + 10);
      svg.appendChild(el("svg:text", { class: "lbl", x: lx, y: ly + 3 }, name));
    }
    if (p) {
      const pts = p.direction_from_deg.map((d, k) => [d, num(p.U_cr_3d_mps[k]), num(p.U_cr_2d_mps[k])]);
      pts.sort((a, b) => a[0] - b[0]);
      for (const [col, cls, id] of [[1, "c3d", "polar-3d"], [2, "c2d", "polar-2d"]]) {
        const s = pts.map(q => { const r = isFinite(q[col]) ? (R * q[col]) / top : R; return xy(q[0], r).map(v => v.toFixed(2)).join(","); });
        svg.appendChild(el("svg:polygon", { class: cls, id: id, points: s.join(" ") }));
      }
      setText("polar-ucr-current", fmt(p.U_cr_3d_at_current_mps, 1));
      if (pts.every(q => q[1] === Infinity)) {
        svg.appendChild(el("svg:text", { class: "lbl", id: "polar-none", x: 0, y: R + 22 }, "no flutter below U_max in any direction"));
      }
    }
    const dir = p ? num(p.current_direction_from_deg) : null;
    if (dir !== null) {
      const [x, y] = xy(dir, R);
      svg.appendChild(el("svg:line", { class: "cur", id: "polar-marker", x1: 0, y1: 0, x2: x.toFixed(2), y2: y.toFixed(2), "data-direction-deg": dir.toFixed(2) }));
      if (windSpeed !== null) {
        const [ux, uy] = xy(dir, (R * windSpeed) / top);
        svg.appendChild(el("svg:circle", { class: "umean", id: "polar-umean", r: 4, cx: ux.toFixed(2), cy: uy.toFixed(2), "data-u-mps": windSpeed.toFixed(3) }));
      }
    }
  }

  let alarmKey = null;
  function renderAlarms(alarms, rejected) {
    const parts = Object.keys(rejected).map(k => k + ": " + rejected[k].count + " rejected (" + rejected[k].last + ")");
    setText("rejected", parts.length ? "Input problems - " + parts.join("; ") : "");
    const key = JSON.stringify(alarms);
    if (key === alarmKey) return;
    alarmKey = key;
    const ul = $("alarms");
    ul.textContent = "";
    for (const a of alarms) {
      ul.appendChild(el("li", { class: "level-" + LEVELS[a.level] }, fmtTime(a.t) + " " + a.source + " " + a.level_name + (a.message ? ": " + a.message : "")));
    }
    if (!alarms.length) ul.appendChild(el("li", { class: "level-ok" }, "no alarms"));
  }

  // ---- plan view: fetched from /bridge.json when the description changes, redrawn when directions change
  let plan = null, planVersion = null, planKey = null;
  function maybeFetchPlan(s) {
    const v = s.bridge ? s.bridge.plan_version : null;
    if (v === null || v === undefined || v === planVersion) return;
    planVersion = v;
    fetch("/bridge.json", { cache: "no-store" }).then(r => r.json()).then(p => {
      plan = p; planKey = null;
      if (probe.snapshot) renderPlan(probe.snapshot);
    }).catch(() => { planVersion = null; });
  }

  function renderPlan(s) {
    if (!plan) return;
    const dirs = {};
    for (const id of Object.keys(s.wind)) { const d = num(s.wind[id].direction_from_deg); dirs[id] = d === null ? null : Math.round(d); }
    const key = JSON.stringify([plan.version, dirs]);
    if (key === planKey) return;
    planKey = key;
    const svg = $("plan");
    svg.textContent = "";
    const pts = plan.girder_en_m.concat(plan.sensors.map(q => q.en_m));
    setText("plan-info", plan.girder_en_m.length ? "girder and " + plan.sensors.length + " sensors" : plan.sensors.length + " sensors");
    if (!pts.length) return;
    let e0 = Infinity, e1 = -Infinity, n0 = Infinity, n1 = -Infinity;
    for (const [e, n] of pts) { e0 = Math.min(e0, e); e1 = Math.max(e1, e); n0 = Math.min(n0, n); n1 = Math.max(n1, n); }
    const box = svg.getBoundingClientRect();
    const aspect = box.width > 0 && box.height > 0 ? box.width / box.height : 4;
    let w = Math.max(e1 - e0, 1), h = Math.max(n1 - n0, 1);
    if (w / h < aspect) w = h * aspect; else h = w / aspect;
    w *= 1.15; h *= 1.15;
    const ce = (e0 + e1) / 2, cn = (n0 + n1) / 2;
    svg.setAttribute("viewBox", [ce - w / 2, -cn - h / 2, w, h].map(v => v.toFixed(3)).join(" "));
    const k = w / Math.max(box.width || 800, 1);  // metres per screen pixel
    if (plan.girder_en_m.length > 1) {
      svg.appendChild(el("svg:polyline", { class: "girder", id: "plan-girder", "vector-effect": "non-scaling-stroke",
        points: plan.girder_en_m.map(([e, n]) => e.toFixed(2) + "," + (-n).toFixed(2)).join(" ") }));
    }
    for (const q of plan.sensors) {
      const kind = ["anemometer", "accelerometer", "gnss"].includes(q.kind) ? q.kind : "other";
      const g = el("svg:g", { id: "plan-" + q.id, class: "s-" + kind, "data-kind": kind,
        transform: "translate(" + q.en_m[0].toFixed(2) + "," + (-q.en_m[1]).toFixed(2) + ")" });
      if (kind === "anemometer") {
        const d = dirs[q.id];
        if (d !== null && d !== undefined) {
          g.setAttribute("data-direction-deg", String(d));
          g.appendChild(el("svg:path", { d: "M0,-14 L6,6 L0,2 L-6,6 Z", transform: "rotate(" + (d + 180) + ") scale(" + k.toFixed(4) + ")" }));
        } else {
          g.appendChild(el("svg:circle", { r: (4 * k).toFixed(3) }));
        }
      } else if (kind === "gnss") {
        g.appendChild(el("svg:rect", { x: (-4 * k).toFixed(3), y: (-4 * k).toFixed(3), width: (8 * k).toFixed(3), height: (8 * k).toFixed(3) }));
      } else {
        g.appendChild(el("svg:circle", { r: (4 * k).toFixed(3) }));
      }
      g.appendChild(el("svg:text", { x: (7 * k).toFixed(3), y: (-7 * k).toFixed(3), "font-size": (11 * k).toFixed(3) }, q.id));
      svg.appendChild(g);
    }
  }

  function render(s) {
    setText("bridge-id", s.bridge && s.bridge.bridge_id ? s.bridge.bridge_id : "-");
    setText("latest-stamp", fmtTime(s.latest_stamp));
    const live = s.liveliness || {};
    setText("liveliness", Object.keys(live).map(k => k + (live[k] ? " up" : " DOWN")).join(", "));
    setText("window", fmt(s.window_s, 0));
    renderFlutter(s.flutter);
    renderWind(s.wind);
    renderResponse(s.response);
    let u = s.flutter ? num(s.flutter.U_mean_mps) : null;
    if (u === null) { const ws = Object.values(s.wind).map(w => num(w.U_mean_mps)).filter(v => v !== null); if (ws.length) u = ws.reduce((a, b) => a + b, 0) / ws.length; }
    renderPolar(s.polar, u);
    renderAlarms(s.alarms, s.rejected);
    const tk = JSON.stringify([s.flutter_trend, s.flutter ? s.flutter.U_cr_mps : null]);
    if (probe.drawTrend && tk !== probe.trendKey) {  // charts.js draws it; redraw only when it changed
      probe.trendKey = tk;
      probe.drawTrend(s.flutter_trend, s.flutter ? s.flutter.U_cr_mps : null);
    }
    maybeFetchPlan(s);
    renderPlan(s);
  }

  function onState(text) {
    const t0 = Date.now();
    const s = JSON.parse(text);
    probe.events += 1;
    probe.snapshot = s;
    const push = t0 - s.server_time_ms;
    probe.push_ms.push(push);
    setText("push-delay", String(Math.round(push) || 0));
    render(s);
    if (s.latest_stamp !== null && s.latest_stamp !== probe.lastStamp) {
      probe.e2e_ms.push(Date.now() - s.latest_stamp * 1000);  // publish -> shown (same machine clock)
      probe.lastStamp = s.latest_stamp;
    }
    if (probe.push_ms.length > 5000) { probe.push_ms.splice(0, 1000); probe.e2e_ms.splice(0, 1000); }
  }

  function connect() {
    // ?poll_ms=N: poll /state.json instead of server-sent events (for proxies that buffer event streams)
    const poll = Number(new URLSearchParams(location.search).get("poll_ms"));
    if (poll > 0) {
      $("conn").textContent = "polling";
      $("conn").className = "conn-up";
      const tick = () => fetch("/state.json", { cache: "no-store" }).then(r => r.text()).then(onState)
        .catch(() => { $("conn").textContent = "reconnecting"; $("conn").className = "conn-down"; })
        .finally(() => setTimeout(tick, Math.max(poll, 20)));
      tick();
      return;
    }
    const es = new EventSource("/events");
    es.onopen = () => { $("conn").textContent = "live"; $("conn").className = "conn-up"; };
    es.onerror = () => { $("conn").textContent = "reconnecting"; $("conn").className = "conn-down"; };
    es.addEventListener("state", (ev) => onState(ev.data));
  }
  connect();
})();
