// The paint studio's page (docs/studio.md): a slider per numeric field; a change is POST /set {path, value},
// answered with the new state (CIELAB, ΔE00, spectra, the image's version). One request at a time: moves
// made meanwhile are merged into the next.
"use strict";
const $ = (id) => document.getElementById(id);
let chart = null;
let busy = false;
let pending = null;  // {path, value} waiting for the request in flight

function fmt(x, d) { return Number(x).toFixed(d); }

function post(url, body) {
  return fetch(url, { method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body) })
    .then((r) => r.json().then((j) => ({ ok: r.ok, j })));
}

function send(change) {
  if (busy) { pending = change; return; }
  busy = true;
  post("/set", change).then(({ ok, j }) => {
    if (ok) { $("error").textContent = ""; show(j, false); } else { $("error").textContent = j.error; }
  }).catch((e) => { $("error").textContent = "the studio is not answering: " + e; })
    .finally(() => {
      busy = false;
      if (pending) { const c = pending; pending = null; send(c); }
    });
}

function buildFields(fields) {
  const box = $("fields");
  box.textContent = "";
  fields.forEach((f, i) => {
    const div = document.createElement("div");
    div.className = "field";
    const label = document.createElement("label");
    label.textContent = f.path;
    const range = (f.min === null ? "(-inf" : (f.min_exclusive ? "(" : "[") + f.min) + ", " +
                  (f.max === null ? "inf)" : f.max + (f.max_exclusive ? ")" : "]"));
    label.title = "validator's range " + range;
    const out = document.createElement("output");
    out.id = "value-" + i;
    out.textContent = Number(f.value).toPrecision(4);
    const input = document.createElement("input");
    input.type = "range";
    input.id = "slider-" + i;
    input.dataset.path = f.path;
    input.min = f.lo; input.max = f.hi; input.step = (f.hi - f.lo) / 1000;
    input.value = f.value;
    input.addEventListener("input", () => {
      out.textContent = Number(input.value).toPrecision(4);
      send({ path: f.path, value: Number(input.value) });
    });
    div.append(label, out, input);
    box.append(div);
  });
}

function show(s, first) {
  $("name").textContent = s.name;
  $("paint").textContent = s.paint;
  $("refkind").textContent = s.reference.kind;
  $("reference").textContent = s.reference.file;
  if (first) buildFields(s.fields);
  $("image").src = s.image.url;
  $("version").textContent = s.version;
  const t = s.timing_ms;
  $("timing").textContent = fmt(t.total, 1) + " ms (model " + fmt(t.model, 1) + ", shade " + fmt(t.shade, 1) +
    ", tone map + PNG " + fmt(t.tonemap + t.png, 1) + ", CIELAB " + fmt(t.lab, 1) + ")";
  const body = $("lab").tBodies[0];
  body.textContent = "";
  for (const r of s.rows) {
    const tr = body.insertRow();
    const cells = [r.geometry, fmt(r.aspecular_deg, 0), fmt(r.lab[0], 2), fmt(r.lab[1], 2), fmt(r.lab[2], 2),
                   fmt(r.reference_lab[0], 2), fmt(r.reference_lab[1], 2), fmt(r.reference_lab[2], 2), fmt(r.dE00, 3)];
    cells.forEach((c) => { tr.insertCell().textContent = c; });
  }
  $("mean").textContent = fmt(s.mean_dE00, 3);
  $("max").textContent = fmt(s.max_dE00, 3);
  plot(s);
}

const colours = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf"];
function plot(s) {
  if (typeof Chart === "undefined") {
    $("nochart").textContent = "Chart.js is not installed (Debian's libjs-chart.js): no plot.";
    return;
  }
  const ds = [];
  s.rows.forEach((r, i) => {
    const c = colours[i % colours.length];
    const label = fmt(r.aspecular_deg, 0) + "°";
    ds.push({ label, data: s.nm.map((x, k) => ({ x, y: r.f[k] })), borderColor: c, pointRadius: 0, borderWidth: 1.5 });
    ds.push({ label: label + " ref", data: s.reference_nm.map((x, k) => ({ x, y: r.reference_f[k] })), borderColor: c,
              borderDash: [5, 4], pointRadius: 0, borderWidth: 1 });
  });
  if (chart) { chart.data.datasets = ds; chart.update("none"); return; }
  chart = new Chart($("spectra"), {
    type: "line", data: { datasets: ds },
    options: { animation: false, responsive: false, parsing: false,
               scales: { x: { type: "linear", title: { display: true, text: "nm" } },
                         y: { type: "logarithmic", title: { display: true, text: "f (sr⁻¹)" } } },
               plugins: { legend: { labels: { boxWidth: 12, font: { size: 10 } } } } },
  });
}

function save(what) {
  post("/save", { file: $("file").value, what }).then(({ ok, j }) => {
    $("saved").textContent = ok ? "saved " + j.saved : "";
    $("error").textContent = ok ? "" : j.error;
  });
}
$("save-paint").addEventListener("click", () => save("paint"));
$("save-formulation").addEventListener("click", () => save("formulation"));

fetch("/studio.json").then((r) => r.json()).then((s) => show(s, true));
