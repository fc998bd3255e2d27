// The live scan dashboard's script (docs/dashboard.md). It follows /events (server-sent events): on
// every (re)connection the server sends the whole scan so far, then each event as it happens, so the
// page starts from nothing at each connection. Values are written with textContent only.
"use strict";

const plots = typeof Chart !== "undefined";
let state;
let dirty = false;
let ended = false;
const charts = {};

function reset() {
  state = { scan: null, samples: [], refits: [], fitModel: null, status: null, end: null, picked: null, sphere: null };
  document.querySelector("#samples tbody").textContent = "";
  document.getElementById("fit-plots").textContent = "";
  for (const k of Object.keys(charts)) {
    charts[k].destroy();
    delete charts[k];
  }
  redraw();
}

const $ = (id) => document.getElementById(id);
function fmt(v, digits) {
  return v === null || v === undefined || !Number.isFinite(v) ? "" : v.toFixed(digits);
}
function num(v) {
  if (v === null || v === undefined || !Number.isFinite(v)) return "?";
  return Math.abs(v) >= 1e4 || (Math.abs(v) < 1e-3 && v !== 0) ? v.toExponential(4) : v.toPrecision(5);
}
function duration(s) {
  if (s === null || s === undefined || !Number.isFinite(s)) return "?";
  if (s < 90) return s.toFixed(0) + " s";
  if (s < 5400) return (s / 60).toFixed(1) + " min";
  return (s / 3600).toFixed(1) + " h";
}
function kv(table, rows) {
  table.textContent = "";
  for (const [k, v, cls] of rows) {
    const tr = table.insertRow();
    tr.insertCell().textContent = k;
    const td = tr.insertCell();
    td.textContent = v;
    if (cls) td.className = cls;
  }
}

// ---- the table ----------------------------------------------------------------------------------------
function sampleRow(s, i) {
  const tr = document.createElement("tr");
  tr.dataset.n = String(s.n);
  const g = s.geometry;
  const cells = [s.n, fmt(g.theta_i, 1), fmt(g.phi_i, 1), fmt(g.theta_o, 1), fmt(g.phi_o, 1), fmt(s.aspecular_deg, 1),
                 fmt(s.lab[0], 2), fmt(s.lab[1], 2), fmt(s.lab[2], 2)];
  const nom = s.nominal;
  cells.push(nom ? fmt(nom.lab[0], 2) : "", nom ? fmt(nom.lab[1], 2) : "", nom ? fmt(nom.lab[2], 2) : "",
             nom ? fmt(nom.dE00, 2) : "");
  const names = ["n", "theta_i", "phi_i", "theta_o", "phi_o", "aspecular", "L", "a", "b",
                 "L_nominal", "a_nominal", "b_nominal", "dE00_nominal", "L_fit", "a_fit", "b_fit", "dE00_fit"];
  for (let c = 0; c < names.length; ++c) {
    const td = tr.insertCell();
    td.className = names[c];
    td.textContent = c < cells.length ? String(cells[c]) : "";
  }
  tr.addEventListener("click", () => { state.picked = i; dirty = true; });
  return tr;
}

function fillFitCells() {
  const rows = document.querySelectorAll("#samples tbody tr");
  const at = state.fitModel ? state.fitModel.samples : [];
  rows.forEach((tr, i) => {
    const m = at[i];
    tr.querySelector(".L_fit").textContent = m ? fmt(m.lab[0], 2) : "";
    tr.querySelector(".a_fit").textContent = m ? fmt(m.lab[1], 2) : "";
    tr.querySelector(".b_fit").textContent = m ? fmt(m.lab[2], 2) : "";
    tr.querySelector(".dE00_fit").textContent = m ? fmt(m.dE00, 2) : "";
    tr.classList.toggle("picked", i === pickedIndex());
  });
}

function pickedIndex() {
  return state.picked !== null ? state.picked : state.samples.length - 1;
}

// ---- panels -------------------------------------------------------------------------------------------
function drawStatus() {
  const st = state.status || {};
  const phase = $("phase");
  phase.textContent = st.phase || "connecting";
  phase.className = st.phase || "";
  const p = st.progress;
  const sum = st.summary;
  const planned = state.scan ? state.scan.planned : sum ? sum.planned : 0;
  const recorded = state.samples.length;
  if (p) {
    $("bar").style.width = (planned ? (100 * p.done) / planned : 0).toFixed(1) + "%";
    let line = `${recorded} of ${planned} samples recorded`;
    if (sum && sum.failed.length) line += `, ${sum.failed.length} failed`;
    line += ` | elapsed ${duration(p.elapsed_s)}`;
    if (st.phase === "measuring") line += ` | time left about ${duration(p.time_left_s)}`;
    $("progress").textContent = line;
  } else if (state.scan) {
    $("progress").textContent = `${recorded} of ${planned} samples recorded`;
  }
  const rig = st.rig;
  if (rig && rig.error) {
    kv($("rig"), [["status", rig.error, "fault"]]);
  } else if (rig) {
    const pos = Object.entries(rig.position_deg).map(([a, v]) => [a.replace(/_/g, " "), v.toFixed(2) + "\u00b0"]);
    const temps = Object.entries(rig.temperatures_c).map(([a, v]) => [a.replace(/_/g, " "), v.toFixed(1) + " \u00b0C"]);
    kv($("rig"), [["motion", rig.motion], ["measurement", rig.measurement], ...pos,
                  ["homed", rig.homed.length === 4 ? "all axes" : rig.homed.join(", ") || "none"],
                  ["lamp", `${rig.lamp}${rig.lamp_on_s > 0 ? ", on for " + duration(rig.lamp_on_s) : ""}`],
                  ["shutter", rig.shutter_open ? "open" : "closed"],
                  ["faults", rig.faults, rig.fault_mask ? "fault" : ""], ...temps]);
  }
  if (sum) {
    kv($("recovery"), [["geometries retried", sum.retried_geometries], ["faults cleared", sum.faults_cleared],
                       ["re-homings", sum.rehomes], ["reconnects", sum.reconnects],
                       ["request retries", sum.request_retries],
                       ["corrupted frames rejected", sum.corrupted_frames_rejected],
                       ["HDR geometries", sum.hdr_geometries],
                       ...sum.failed.map((f) => ["failed #" + f.index, f.reason, "fault"])]);
  }
  const notes = [];
  if (!plots) notes.push("Plots need Chart.js, which is not installed here (Debian's libjs-chart.js: run " +
                         "scripts/setup); the tables work without it.");
  if (state.end) {
    notes.push(state.end.ok ? "The scan has ended: this is its final state." :
                              "The scan stopped: " + state.end.message);
  }
  if (ended) notes.push("The dashboard's server has stopped (the scan's command has ended).");
  $("notice").textContent = notes.join(" ");
}

function drawScan() {
  const s = state.scan;
  if (!s) return;
  $("plan").textContent = `\u2014 ${s.plan}, ${s.planned} geometries`;
  const inst = s.instrument || {};
  kv($("instrument"), [["model", inst.model || ""], ["serial", inst.serial || ""], ["firmware", inst.firmware || ""],
                       ["transport", inst.transport || ""]]);
  $("nominal-note").textContent = s.nominal ? "Nominal: " + s.nominal + "." : "No nominal paint (scan with --compare).";
  $("fit-section").style.display = s.fit_parameters.length ? "" : "none";
}

function drawFit() {
  const last = state.refits[state.refits.length - 1];
  if (!state.scan || !state.scan.fit_parameters.length) return;
  const rows = [["refits", String(state.refits.filter((r) => r.parameters).length)]];
  if (last) rows.push(["last", `after sample ${last.n}: ${last.status}`]);
  const good = [...state.refits].reverse().find((r) => r.parameters);
  if (good) {
    good.parameters.forEach((p, j) => rows.push([`p${j + 1} ${p.path}`,
                                                 `${num(p.value)} \u00b1 ${num(p.u_scaled)}${p.at_bound ? " (at bound)" : ""}`]));
    rows.push(["mean / max \u0394E00", `${fmt(good.mean_dE00, 3)} / ${fmt(good.max_dE00, 3)}`]);
  }
  kv($("fit"), rows);
}

// ---- plots --------------------------------------------------------------------------------------------
const colours = { measured: "#1f3a5f", nominal: "#d9822b", fit: "#2e8b57", L: "#333333", a: "#c0392b", b: "#2f6fd6" };

function chart(id, canvas, config) {
  if (!charts[id]) {
    config.options = Object.assign({ animation: false, responsive: true, maintainAspectRatio: false,
                                     plugins: { legend: { labels: { boxWidth: 12 } } } }, config.options || {});
    charts[id] = new Chart(canvas, config);
  }
  return charts[id];
}

function axes(x, y) {
  return { x: { type: "linear", title: { display: true, text: x } }, y: { type: "linear", title: { display: true, text: y } } };
}

function set(ch, datasets) {
  ch.data.datasets = datasets;
  ch.update("none");
}

function byAspecular(values) {
  return values.filter((p) => Number.isFinite(p.y)).sort((p, q) => p.x - q.x);
}

function drawLabPlots() {
  const ss = state.samples;
  const fm = state.fitModel ? state.fitModel.samples : [];
  const lab = chart("lab", $("lab-plot"), { type: "scatter", data: { datasets: [] },
                                            options: { scales: axes("aspecular angle (\u00b0)", "L*, a*, b*") } });
  const ds = [];
  ["L", "a", "b"].forEach((name, k) => {
    const c = colours[name];
    ds.push({ label: name + "* measured", data: byAspecular(ss.map((s) => ({ x: s.aspecular_deg, y: s.lab[k] }))),
              borderColor: c, backgroundColor: c, pointRadius: 4 });
    if (ss.some((s) => s.nominal))
      ds.push({ label: name + "* nominal", data: byAspecular(ss.filter((s) => s.nominal).map((s) => ({ x: s.aspecular_deg, y: s.nominal.lab[k] }))),
                borderColor: c, backgroundColor: c, showLine: true, pointRadius: 0, borderWidth: 1 });
    if (fm.length)
      ds.push({ label: name + "* fit", data: byAspecular(fm.map((m, i) => ({ x: ss[i].aspecular_deg, y: m.lab[k] }))),
                borderColor: c, backgroundColor: c, showLine: true, pointRadius: 0, borderWidth: 1, borderDash: [5, 4] });
  });
  set(lab, ds);
  const de = chart("de", $("de-plot"), { type: "scatter", data: { datasets: [] },
                                         options: { scales: axes("aspecular angle (\u00b0)", "\u0394E00") } });
  const dd = [];
  if (ss.some((s) => s.nominal))
    dd.push({ label: "measured vs nominal", data: byAspecular(ss.filter((s) => s.nominal).map((s) => ({ x: s.aspecular_deg, y: s.nominal.dE00 }))),
              borderColor: colours.nominal, backgroundColor: colours.nominal, pointRadius: 4 });
  if (fm.length)
    dd.push({ label: "measured vs fit", data: byAspecular(fm.map((m, i) => ({ x: ss[i].aspecular_deg, y: m.dE00 }))),
              borderColor: colours.fit, backgroundColor: colours.fit, pointRadius: 4, pointStyle: "rectRot" });
  set(de, dd);
}

function drawSpectrum() {
  const i = pickedIndex();
  const s = state.samples[i];
  const sp = chart("spectrum", $("spectrum-plot"), { type: "scatter", data: { datasets: [] },
                                                     options: { scales: axes("wavelength (nm)", "f (sr\u207b\u00b9)") } });
  if (!s || !state.scan) {
    set(sp, []);
    return;
  }
  const g = s.geometry;
  $("spectrum-which").textContent = `\u2014 sample ${s.n}: \u03b8i ${g.theta_i}\u00b0, \u03c6i ${g.phi_i}\u00b0, ` +
                                    `\u03b8o ${g.theta_o}\u00b0, \u03c6o ${g.phi_o}\u00b0 (aspecular ${fmt(s.aspecular_deg, 1)}\u00b0)`;
  const nm = state.scan.wavelengths_nm;
  const pts = (f) => f.map((v, l) => ({ x: nm[l], y: v }));
  const ds = [
    { label: "measured + u", data: pts(s.f.map((v, l) => v + s.u[l])), borderColor: "rgba(31,58,95,0)",
      backgroundColor: "rgba(31,58,95,0.18)", showLine: true, pointRadius: 0, fill: "+1" },
    { label: "measured \u2212 u", data: pts(s.f.map((v, l) => v - s.u[l])), borderColor: "rgba(31,58,95,0)",
      showLine: true, pointRadius: 0 },
    { label: "measured", data: pts(s.f), borderColor: colours.measured, backgroundColor: colours.measured,
      showLine: true, pointRadius: 2 },
  ];
  if (s.nominal)
    ds.push({ label: "nominal", data: pts(s.nominal.f), borderColor: colours.nominal, backgroundColor: colours.nominal,
              showLine: true, pointRadius: 0 });
  const m = state.fitModel ? state.fitModel.samples[i] : null;
  if (m) ds.push({ label: `fit (after sample ${state.fitModel.n})`, data: pts(m.f), borderColor: colours.fit,
                   backgroundColor: colours.fit, showLine: true, pointRadius: 0, borderDash: [5, 4] });
  sp.options.plugins.legend.labels.filter = (item) => !item.text.startsWith("measured ");
  set(sp, ds);
}

function drawFitPlots() {
  if (!state.scan) return;
  const box = $("fit-plots");
  state.scan.fit_parameters.forEach((path, j) => {
    const id = "fit" + j;
    if (!charts[id]) {
      const div = document.createElement("div");
      div.className = "plot";
      const canvas = document.createElement("canvas");
      div.appendChild(canvas);
      box.appendChild(div);
      chart(id, canvas, { type: "scatter", data: { datasets: [] }, options: { scales: axes("samples", `p${j + 1} ${path}`) } });
    }
    const good = state.refits.filter((r) => r.parameters);
    const band = (sign) => good.map((r) => {
      const p = r.parameters[j];
      return { x: r.n, y: Number.isFinite(p.u_scaled) ? p.value + sign * p.u_scaled : p.value };
    });
    set(charts[id], [
      { label: "+u", data: band(1), borderColor: "rgba(46,139,87,0)", backgroundColor: "rgba(46,139,87,0.2)",
        showLine: true, pointRadius: 0, fill: "+1" },
      { label: "\u2212u", data: band(-1), borderColor: "rgba(46,139,87,0)", showLine: true, pointRadius: 0 },
      { label: `p${j + 1}`, data: good.map((r) => ({ x: r.n, y: r.parameters[j].value })), borderColor: colours.fit,
        backgroundColor: colours.fit, showLine: true, pointRadius: 3 },
    ]);
    charts[id].options.plugins.legend.display = false;
  });
}

// ---- drawing, at most once a frame --------------------------------------------------------------------
// The split sphere of the nominal against the current fit: a PNG the server renders after each refit.
let sphereShown = -1;
function drawSphere() {
  const d = state.sphere;
  $("sphere-section").style.display = state.scan && state.scan.fit_parameters.length ? "" : "none";
  if (!d || d.n === sphereShown) return;
  sphereShown = d.n;
  $("sphere-which").textContent = `\u2014 after sample ${d.n}`;
  if (d.png) {
    $("sphere").src = "data:image/png;base64," + d.png;
    document.body.dataset.sphere = String(d.n);
  } else {
    $("sphere-note").textContent = "The sphere could not be rendered: " + d.error;
  }
}

function redraw() {
  drawScan();
  drawStatus();
  fillFitCells();
  drawFit();
  drawSphere();
  if (plots) {
    drawLabPlots();
    drawSpectrum();
    drawFitPlots();
  }
  document.body.dataset.samples = String(state.samples.length);
  document.body.dataset.phase = state.status ? state.status.phase : "";
}

function frame() {
  if (dirty) {
    dirty = false;
    redraw();
  }
  requestAnimationFrame(frame);
}

// ---- the stream ---------------------------------------------------------------------------------------
function on(source, type, handle) {
  source.addEventListener(type, (e) => {
    handle(JSON.parse(e.data));
    dirty = true;
  });
}

function connect() {
  const source = new EventSource("/events");
  source.onopen = () => {
    reset();
    sphereShown = -1;
  };
  on(source, "scan", (d) => { state.scan = d; });
  on(source, "sample", (d) => {
    const tbody = document.querySelector("#samples tbody");
    tbody.appendChild(sampleRow(d, state.samples.length));
    state.samples.push(d);
  });
  on(source, "refit", (d) => { state.refits.push(d); });
  on(source, "fit_model", (d) => { state.fitModel = d; });
  on(source, "sphere", (d) => { state.sphere = d; });
  on(source, "status", (d) => { state.status = d; });
  on(source, "end", (d) => { state.end = d; });
  source.onerror = () => {
    if (state.end) {
      // The scan has ended and its command with it: keep what is shown, stop trying.
      source.close();
      ended = true;
      dirty = true;
    }
  };
}

reset();
connect();
requestAnimationFrame(frame);
