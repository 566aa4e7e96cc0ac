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

  // ---- a chart's canvas at the device's pixel ratio, cleared: {cv, g, W, H} (CSS pixels), null if absent
  function canvas(id, w0, h0) {
    const cv = $(id);
    if (!cv) return null;
    const dpr = window.devicePixelRatio || 1;
    const W = cv.clientWidth || w0, H = cv.clientHeight || h0;
    if (cv.width !== Math.round(W * dpr)) { cv.width = Math.round(W * dpr); cv.height = Math.round(H * dpr); }
    const g = cv.getContext("2d");
    g.setTransform(dpr, 0, 0, dpr, 0, 0);
    g.clearRect(0, 0, W, H);
    return { cv, g, W, H };
  }

  // ---- drawing: one chart = shaded min/max band + mean line per series, shared time axis
  function draw(id, t0, t1, series, opts) {
    const c = canvas(id, 600, 150);
    if (!c) return;
    const { cv, g, W, H } = c;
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
    for (const src of ["predicted", "measured", "estimated"]) {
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
    draw("chart-estimate", t0, t1, estimateSeries(r, axis), { ylabel: (r ? r.sensor + " " + "xyz"[axis] : "estimate") + " [" + (r ? r.unit : "-") + "]" });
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

  // estimated (state_estimator, +-2 sigma band from its std) vs measured at the chosen sensor; a GNSS sensor
  // measures the total displacement and the estimate is the dynamic part: its mean over the range is removed
  function estimateSeries(r, axis) {
    const out = [];
    if (!r) return out;
    const e = r.estimated, m = r.measured, gnss = r.sensor.startsWith("gnss/");
    if (e) {
      const mean = e.mean[axis].map(num), sd = e.std[axis].map(num);
      out.push({ label: "estimated \u00b12\u03c3", t: e.t, mean: mean, color: "#6a1b9a", dash: [],
        min: mean.map((v, k) => (v === null || sd[k] === null ? null : v - 2 * sd[k])),
        max: mean.map((v, k) => (v === null || sd[k] === null ? null : v + 2 * sd[k])) });
    }
    if (m) {
      let off = 0;
      if (gnss) {
        const v = m.mean[axis].map(num).filter(x => x !== null && isFinite(x));
        off = v.length ? v.reduce((a, b) => a + b, 0) / v.length : 0;
      }
      const sh = (a) => a.map(x => { const v = num(x); return v === null ? null : v - off; });
      out.push({ label: gnss ? "measured \u2212 its mean" : "measured", t: m.t, mean: sh(m.mean[axis]),
        min: sh(m.min[axis]), max: sh(m.max[axis]), color: "#c62828", dash: [6, 3] });
    }
    return out;
  }

  // ---- measured damping vs wind speed (the flutter monitor's trend document, from the pushed snapshot):
  // windows with +-2 sigma error bars, the fit, its zero crossing U_cr with the interval, the predicted U_cr
  function drawTrend(tr, predictedFallback) {
    const c = canvas("chart-trend", 400, 200);
    if (!c) return;
    const { cv, g, W, H } = c;
    const L = 56, R = 10, T = 16, B = 30, pw = W - L - R, ph = H - T - B;
    const U = tr ? tr.U_mps : [], y = tr ? tr.y : [], s = tr ? tr.y_std : [];
    const pred = tr && tr.U_cr_predicted_mps !== null ? tr.U_cr_predicted_mps : num(predictedFallback);
    const marks = [tr && tr.U_cr_mps, tr && tr.U_lo_mps, tr && tr.U_hi_mps, pred].filter(v => v !== null && v !== undefined && isFinite(v));
    let umax = Math.max(1, ...U, ...marks) * 1.1;
    let lo = 0, hi = 0;
    U.forEach((u, k) => { lo = Math.min(lo, y[k] - 2 * s[k]); hi = Math.max(hi, y[k] + 2 * s[k]); });
    if (!(hi > lo)) { lo = -1; hi = 1; }
    const pad = 0.08 * (hi - lo); lo -= pad; hi += pad;
    const X = (u) => L + (pw * u) / umax, Y = (v) => T + (ph * (hi - v)) / (hi - lo);
    g.font = "11px system-ui, sans-serif"; g.strokeStyle = "#dde1e6"; g.fillStyle = "#556"; g.lineWidth = 1;
    const ys = niceStep(hi - lo, 4);
    g.textAlign = "right"; g.textBaseline = "middle";
    for (let v = Math.ceil(lo / ys) * ys; v <= hi + 1e-12; v += ys) {
      g.beginPath(); g.moveTo(L, Y(v)); g.lineTo(L + pw, Y(v)); g.stroke();
      g.fillText(Math.abs(v) < 1e-12 ? "0" : +v.toPrecision(3) + "", L - 4, Y(v));
    }
    const xs = niceStep(umax, 6);
    g.textAlign = "center"; g.textBaseline = "top";
    for (let u = 0; u <= umax; u += xs) {
      g.beginPath(); g.moveTo(X(u), T); g.lineTo(X(u), T + ph); g.stroke();
      g.fillText(String(+u.toPrecision(4)), X(u), T + ph + 4);
    }
    g.fillText("mean wind speed U [m/s]", L + pw / 2, T + ph + 16);
    g.strokeStyle = "#99a"; g.strokeRect(L, T, pw, ph);
    g.save(); g.translate(12, T + ph / 2); g.rotate(-Math.PI / 2); g.textAlign = "center"; g.textBaseline = "middle";
    g.fillText((tr && tr.indicator) || "damping indicator", 0, 0); g.restore();
    g.save(); g.beginPath(); g.rect(L, T, pw, ph); g.clip();
    g.strokeStyle = "#333"; g.beginPath(); g.moveTo(L, Y(0)); g.lineTo(L + pw, Y(0)); g.stroke();  // zero damping
    if (tr && tr.U_lo_mps !== null) {  // interval of U_cr (to the right edge when unbounded: only a lower bound)
      const a = X(tr.U_lo_mps), b = tr.U_hi_mps === null ? L + pw : X(tr.U_hi_mps);
      g.globalAlpha = 0.2; g.fillStyle = "#ef6c00"; g.fillRect(a, T, b - a, ph); g.globalAlpha = 1;
    }
    let curve = 0;
    if (tr && tr.fit_U_mps.length > 1) {
      g.strokeStyle = "#1565c0"; g.lineWidth = 1.6; g.beginPath();
      tr.fit_U_mps.forEach((u, k) => (k ? g.lineTo(X(u), Y(tr.fit_y[k])) : g.moveTo(X(u), Y(tr.fit_y[k]))));
      g.stroke(); curve = tr.fit_U_mps.length;
    }
    g.strokeStyle = "#222"; g.fillStyle = "#222"; g.lineWidth = 1;
    U.forEach((u, k) => {
      g.beginPath(); g.moveTo(X(u), Y(y[k] - 2 * s[k])); g.lineTo(X(u), Y(y[k] + 2 * s[k])); g.stroke();
      g.fillRect(X(u) - 2.5, Y(y[k]) - 2.5, 5, 5);
    });
    if (tr && tr.U_cr_mps !== null) {
      g.strokeStyle = "#ef6c00"; g.lineWidth = 2; g.beginPath(); g.moveTo(X(tr.U_cr_mps), T); g.lineTo(X(tr.U_cr_mps), T + ph); g.stroke();
    }
    if (pred !== null && isFinite(pred)) {
      g.strokeStyle = "#2e7d32"; g.lineWidth = 2; g.setLineDash([6, 3]);
      g.beginPath(); g.moveTo(X(pred), T); g.lineTo(X(pred), T + ph); g.stroke(); g.setLineDash([]);
    }
    g.restore();
    g.textAlign = "left"; g.textBaseline = "middle";
    let x = L + 6;
    for (const [lab, col, dash] of [["windows \u00b12\u03c3", "#222", []], ["fit", "#1565c0", []],
      ["measured U_cr + interval", "#ef6c00", []], ["predicted U_cr", "#2e7d32", [6, 3]]]) {
      g.strokeStyle = col; g.lineWidth = 2; g.setLineDash(dash);
      g.beginPath(); g.moveTo(x, 8); g.lineTo(x + 16, 8); g.stroke(); g.setLineDash([]);
      g.fillStyle = "#333"; g.fillText(lab, x + 20, 8); x += 28 + g.measureText(lab).width;
    }
    if (!U.length) { g.fillStyle = "#888"; g.textAlign = "center"; g.fillText("no OMA windows yet", L + pw / 2, T + ph / 2); }
    const info = $("trend-info");
    if (info) {
      const f = (v) => (v === null || v === undefined ? "-" : v.toFixed(1));
      info.textContent = !tr ? "no trend document yet" : tr.usable
        ? "measured U_cr " + f(tr.U_cr_mps) + " m/s [" + f(tr.U_lo_mps) + ", " + (tr.U_hi_mps === null ? "\u221e" : f(tr.U_hi_mps)) +
          "] from " + U.length + " windows" + (tr.method ? " (" + tr.method + ")" : "") + "; predicted " + (pred === null ? "none below the solver's limit" : f(pred) + " m/s")
        : "no measured margin: " + tr.reason;
    }
    probe.trend = { points: U.length, curve: curve, umax: umax, lo: lo, hi: hi };
    cv.dataset.points = String(U.length);
  }
  probe.drawTrend = drawTrend;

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
