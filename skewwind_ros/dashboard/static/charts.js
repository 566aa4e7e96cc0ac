// skewwind dashboard: zoomable time histories drawn on plain canvases from /history.json.
// No dependencies, no inline script. Drag across a chart to zoom all of them to that time range, the mouse
// wheel zooms about the cursor, double-click (or "live") returns to the live span.
"use strict";
(function () {
  const $ = (id) => document.getElementById(id);
  const probe = (window.__skewwind = window.__skewwind || {});
  probe.charts = {};
  const COLORS = ["#1565c0", "#ef6c00", "#2e7d32", "#6a1b9a", "#c62828", "#00838f", "#5d4037", "#ad1457"];
  const DASHES = [[], [6, 3], [2, 2], [8, 3, 2, 3]];
  const FETCH_MS = 2000;
  let zoom = null;          // [t0, t1] while zoomed, null = follow the newest data
  let last = null;          // the last history answer
  let busy = false;

  function num(x) {
    if (x === "inf") return Infinity;
    if (x === "-inf") return -Infinity;
    return typeof x === "number" ? x : null;
  }
  function fmtT(t, span) {
    if (t > 1e8) {  // wall-clock stamps: UTC time of day
      const s = new Date(t * 1000).toISOString();
      return span > 7200 ? s.slice(11, 16) : span < 30 ? s.slice(11, 21) : s.slice(11, 19);
    }
    return span > 7200 ? (t / 3600).toFixed(1) + " h" : t.toFixed(span < 60 ? 1 : 0) + " s";
  }
  function niceStep(range, n) {
    const raw = range / Math.max(n, 1), p = Math.pow(10, Math.floor(Math.log10(raw)));
    const f = raw / p;
    return (f < 1.5 ? 1 : f < 3 ? 2 : f < 7 ? 5 : 10) * p;
  }

  // ---- drawing: one chart = shaded min/max band + mean line per series, shared time axis
  function draw(id, t0, t1, series, opts) {
    const cv = $(id);
    if (!cv) return;
    const dpr = window.devicePixelRatio || 1;
    const W = cv.clientWidth || 600, H = cv.clientHeight || 150;
    if (cv.width !== Math.round(W * dpr)) { cv.width = Math.round(W * dpr); cv.height = Math.round(H * dpr); }
    const g = cv.getContext("2d");
    g.setTransform(dpr, 0, 0, dpr, 0, 0);
    g.clearRect(0, 0, W, H);
    const L = 56, R = 10, T = 16, B = 22, pw = W - L - R, ph = H - T - B;
    let lo = Infinity, hi = -Infinity, n = 0;
    for (const s of series) for (let k = 0; k < s.t.length; k++) {
      for (const v of [num(s.min[k]), num(s.max[k]), num(s.mean[k])]) {
        if (v !== null && isFinite(v)) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
      }
    }
    if (opts.range) { lo = opts.range[0]; hi = opts.range[1]; }
    if (!(hi >= lo)) { lo = 0; hi = 1; }
    if (hi === lo) { lo -= 0.5 * (Math.abs(lo) || 1); hi += 0.5 * (Math.abs(hi) || 1); }
    if (!opts.range) { const pad = 0.05 * (hi - lo); lo -= pad; hi += pad; }
    const X = (t) => L + (pw * (t - t0)) / Math.max(t1 - t0, 1e-9);
    const Y = (v) => (v === Infinity ? T : v === -Infinity ? T + ph : T + (ph * (hi - v)) / (hi - lo));
    // axes, grid, ticks
    g.font = "11px system-ui, sans-serif";
    g.strokeStyle = "#dde1e6"; g.fillStyle = "#556"; g.lineWidth = 1;
    const ys = opts.yStep || niceStep(hi - lo, 4);
    g.textAlign = "right"; g.textBaseline = "middle";
    for (let v = Math.ceil(lo / ys) * ys; v <= hi + 1e-9; v += ys) {
      g.beginPath(); g.moveTo(L, Y(v)); g.lineTo(L + pw, Y(v)); g.stroke();
      g.fillText(Math.abs(v) < 1e-12 ? "0" : +v.toPrecision(4) + "", L - 4, Y(v));
    }
    const xs = niceStep(t1 - t0, 6);
    g.textAlign = "center"; g.textBaseline = "top";
    for (let t = Math.ceil(t0 / xs) * xs; t <= t1; t += xs) {
      g.beginPath(); g.moveTo(X(t), T); g.lineTo(X(t), T + ph); g.stroke();
      g.fillText(fmtT(t, t1 - t0), X(t), T + ph + 4);
    }
    g.strokeStyle = "#99a"; g.strokeRect(L, T, pw, ph);
    g.save(); g.translate(12, T + ph / 2); g.rotate(-Math.PI / 2); g.textAlign = "center"; g.textBaseline = "middle";
    g.fillText(opts.ylabel, 0, 0); g.restore();
    g.save(); g.beginPath(); g.rect(L, T, pw, ph); g.clip();
    series.forEach((s, i) => {
      const col = s.color || COLORS[i % COLORS.length];
      const pts = [];
      for (let k = 0; k < s.t.length; k++) {
        const m = num(s.mean[k]);
        if (m !== null) pts.push([X(s.t[k]), Y(m), Y(num(s.min[k]) ?? m), Y(num(s.max[k]) ?? m)]);
      }
      n += pts.length;
      if (opts.dots) {
        g.fillStyle = col;
        for (const p of pts) g.fillRect(p[0] - 1.5, p[1] - 1.5, 3, 3);
        return;
      }
      if (pts.length > 1) {  // the envelope: min/max of every sample in each bin
        g.globalAlpha = 0.18; g.fillStyle = col; g.beginPath();
        pts.forEach((p, k) => (k ? g.lineTo(p[0], p[3]) : g.moveTo(p[0], p[3])));
        for (let k = pts.length - 1; k >= 0; k--) g.lineTo(pts[k][0], pts[k][2]);
        g.closePath(); g.fill(); g.globalAlpha = 1;
      }
      g.strokeStyle = col; g.lineWidth = 1.4; g.setLineDash(s.dash || DASHES[i % DASHES.length]);
      g.beginPath();
      pts.forEach((p, k) => (k ? g.lineTo(p[0], p[1]) : g.moveTo(p[0], p[1])));
      g.stroke(); g.setLineDash([]);
      if (pts.length === 1) { g.fillStyle = col; g.fillRect(pts[0][0] - 2, pts[0][1] - 2, 4, 4); }
    });
    g.restore();
    // legend
    g.textAlign = "left"; g.textBaseline = "middle";
    let x = L + 6;
    series.forEach((s, i) => {
      const col = s.color || COLORS[i % COLORS.length];
      g.strokeStyle = col; g.fillStyle = col; g.lineWidth = 2; g.setLineDash(s.dash || DASHES[i % DASHES.length]);
      g.beginPath(); g.moveTo(x, 8); g.lineTo(x + 16, 8); g.stroke(); g.setLineDash([]);
      g.fillStyle = "#333"; g.fillText(s.label, x + 20, 8);
      x += 28 + g.measureText(s.label).width;
    });
    if (!n) { g.fillStyle = "#888"; g.textAlign = "center"; g.fillText("no data in this range", L + pw / 2, T + ph / 2); }
    probe.charts[id] = { points: n, series: series.length, t0: t0, t1: t1, lo: lo, hi: hi };
    cv.dataset.points = String(n);
  }

  function render(h) {
    // live: the time axis starts at the oldest sample shown when the data is younger than the span
    const ids = Object.keys(h.wind);
    let first = Infinity;
    for (const id of ids) if (h.wind[id].t.length) first = Math.min(first, h.wind[id].t[0]);
    for (const src of ["predicted", "measured"]) {
      const q = h.response && h.response[src];
      if (q && q.t.length) first = Math.min(first, q.t[0]);
    }
    if (h.flutter && h.flutter.t.length) first = Math.min(first, h.flutter.t[0]);
    const t1 = h.t1, t0 = zoom || !isFinite(first) || first >= t1 ? h.t0 : Math.max(h.t0, first);
    h.drawn = [t0, t1];
    draw("chart-wind-speed", t0, t1, ids.map(id => ({ label: id, ...h.wind[id].speed_mps, t: h.wind[id].t })),
      { ylabel: "speed [m/s]" });
    draw("chart-wind-dir", t0, t1, ids.map(id => {
      const w = h.wind[id];
      return { label: id, t: w.t, mean: w.direction_from_deg, min: w.direction_from_deg, max: w.direction_from_deg };
    }), { ylabel: "from [deg]", range: [0, 360], yStep: 90, dots: true });
    const r = h.response, axis = Number($("hist-axis").value);
    const rs = [];
    if (r) {
      for (const [src, dash, col] of [["predicted", [], "#1565c0"], ["measured", [6, 3], "#c62828"]]) {
        const q = r[src];
        if (q) rs.push({ label: src, t: q.t, mean: q.mean[axis], min: q.min[axis], max: q.max[axis], dash: dash, color: col });
      }
    }
    draw("chart-response", t0, t1, rs, { ylabel: (r ? r.sensor + " " + "xyz"[axis] : "response") + " [" + (r ? r.unit : "-") + "]" });
    const f = h.flutter;
    draw("chart-margin", t0, t1, f ? [{ label: "margin U_cr/U_mean", t: f.t, ...f.margin, color: "#2e7d32" }] : [],
      { ylabel: "flutter margin [-]" });
    const res = [];
    for (const id of ids) res.push(h.wind[id].resolution_s);
    const rr = res.length ? Math.max(...res) : 0;
    $("hist-info").textContent = fmtT(t0, t1 - t0) + " \u2013 " + fmtT(t1, t1 - t0) +
      (rr > 0 ? " \u00b7 bins of " + rr.toPrecision(3) + " s (mean line, min\u2013max band)" : " \u00b7 every sample") +
      (zoom ? " \u00b7 zoomed (double-click: live)" : " \u00b7 live");
    updateSensors(h.sensors, r ? r.sensor : null);
  }

  function updateSensors(list, current) {
    const sel = $("hist-sensor");
    const key = list.join(",");
    if (sel.dataset.key === key) return;
    sel.dataset.key = key;
    const keep = sel.value || current;
    sel.textContent = "";
    for (const s of list) { const o = document.createElement("option"); o.value = s; o.textContent = s; sel.appendChild(o); }
    if (list.includes(keep)) sel.value = keep;
    if (!current && list.length) fetchHistory();
  }

  function fetchHistory() {
    if (busy) return;
    busy = true;
    const q = new URLSearchParams();
    const cv = $("chart-response");
    q.set("points", String(Math.max(50, Math.min(1500, Math.round((cv && cv.clientWidth) || 600)))));
    if (zoom) { q.set("t1", String(zoom[1])); q.set("span_s", String(Math.max(zoom[1] - zoom[0], 0.5))); }
    else q.set("span_s", $("hist-span").value);
    if ($("hist-sensor").value) q.set("sensor", $("hist-sensor").value);
    fetch("/history.json?" + q.toString(), { cache: "no-store" }).then(r => r.json()).then(h => {
      last = h; probe.history = h; probe.historyFetches = (probe.historyFetches || 0) + 1;
      render(h);
    }).catch(() => {}).finally(() => { busy = false; });
  }

  // ---- zoom: drag to select a range, wheel about the cursor, double-click back to live
  function tAt(cv, clientX) {
    const b = cv.getBoundingClientRect(), L = 56, R = 10;
    const f = Math.min(Math.max((clientX - b.left - L) / Math.max(b.width - L - R, 1), 0), 1);
    return last.drawn[0] + f * (last.drawn[1] - last.drawn[0]);
  }
  function setZoom(a, b) {
    if (!last || !(b - a > 0.2)) return;
    zoom = [a, b];
    fetchHistory();
  }
  for (const cv of document.querySelectorAll("canvas.chart")) {
    let down = null;
    cv.addEventListener("mousedown", (e) => { if (last) down = e.clientX; });
    cv.addEventListener("mouseup", (e) => {
      if (down !== null && Math.abs(e.clientX - down) > 4) {
        const a = tAt(cv, down), b = tAt(cv, e.clientX);
        setZoom(Math.min(a, b), Math.max(a, b));
      }
      down = null;
    });
    cv.addEventListener("wheel", (e) => {
      if (!last) return;
      e.preventDefault();
      const c = tAt(cv, e.clientX), k = e.deltaY < 0 ? 0.5 : 2;
      setZoom(c - (c - last.drawn[0]) * k, c + (last.drawn[1] - c) * k);
    }, { passive: false });
    cv.addEventListener("dblclick", () => { zoom = null; fetchHistory(); });
  }
  $("hist-live").addEventListener("click", () => { zoom = null; fetchHistory(); });
  for (const id of ["hist-span", "hist-sensor"]) $(id).addEventListener("change", () => { zoom = null; fetchHistory(); });
  $("hist-axis").addEventListener("change", () => { if (last) render(last); });
  window.addEventListener("resize", () => { if (last) render(last); });
  probe.zoomHistory = setZoom;  // scripts and tests: zoom to [t0, t1] as a drag would
  setInterval(() => { if (!zoom) fetchHistory(); }, FETCH_MS);
  fetchHistory();
})();
