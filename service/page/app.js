// backhoe-planner web page: plan a path, draw the arm from the server's pins, plot the rods,
// simulate. Plain JS and SVG, no libraries, nothing from the network but this service's API.
// Every pin position comes from POST /kinematics with "points": true; the linkage math lives
// only in Python.
"use strict";

const SVG_NS = "http://www.w3.org/2000/svg";
const METHODS = ["quintic", "lspb", "toppra", "min_jerk"];
const METHOD_COLOURS = {quintic: "#0072b2", lspb: "#e69f00", toppra: "#009e73", min_jerk: "#cc79a7"};
const JOINTS = ["boom", "stick", "bucket"];
const JOINT_COLOURS = {boom: "#0072b2", stick: "#d55e00", bucket: "#009e73"};
const LIMIT_COLOUR = "#c0392b";
const MAX_FRAMES = 400;
const DEG = Math.PI / 180;

const state = {
  machine: null,        // GET /machines/{id}
  scenarios: [],        // GET /scenarios
  plans: [],            // [{method, request, response, frames}]
  active: null,         // method shown in the arm view
  reference: null,      // {x: [], y: []} requested path
  simulation: null,     // POST /simulate answer
  t: 0,
  duration: 0,
  playing: false,
  planPlots: [],
  simPlots: [],
  view: null,           // world -> arm view pixels
  generation: 0,
  workspaces: new Map(), // "machine bucket angle" -> GET /machines/{id}/workspace answer (promise)
};
const WORKSPACE_STEP = 0.02;  // rad: bucket angles are rounded to this for the workspace requests

const $ = (id) => document.getElementById(id);

// ---------------------------------------------------------------------------------------------
// API

class ApiError extends Error {
  constructor(status, error, context) {
    super(error.message || `HTTP ${status}`);
    this.status = status;
    this.error = error;
    this.context = context;
  }
}

async function send(method, path, body, context, accept = "application/json") {
  // The fetch every API call goes through: the API key, and errors as ApiError.
  const headers = {Accept: accept};
  const key = $("api-key").value.trim();
  if (key) headers["X-API-Key"] = key;
  if (body !== undefined) headers["Content-Type"] = "application/json";
  let response;
  try {
    response = await fetch(path, {method, headers, body: body === undefined ? undefined : JSON.stringify(body)});
  } catch (exc) {
    throw new ApiError(0, {code: "network", message: `the service did not answer (${exc.message})`}, context);
  }
  if (!response.ok) {
    const text = await response.text();
    let data = null;
    try { data = text ? JSON.parse(text) : null; } catch (exc) { data = null; }
    const error = data && data.error ? data.error
      : {code: `http_${response.status}`, message: text.slice(0, 300) || response.statusText};
    throw new ApiError(response.status, error, context);
  }
  return response;
}

async function api(method, path, body, context) {
  const text = await (await send(method, path, body, context)).text();
  return text ? JSON.parse(text) : null;
}

const DOWNLOADS = {
  // Label, Accept header, request change and file suffix of each export of /plan and /simulate.
  csv: {label: "CSV", accept: "text/csv", format: null, suffix: ".csv"},
  joint_trajectory: {label: "JointTrajectory", accept: "application/json", format: "joint_trajectory",
                     suffix: "-joint_trajectory.json"},
  json: {label: "JSON", accept: "application/json", format: null, suffix: ".json"},
};

function saveFile(blob, filename) {
  const url = URL.createObjectURL(blob);
  const link = document.createElement("a");
  link.href = url;
  link.download = filename;
  document.body.appendChild(link);
  link.click();
  link.remove();
  setTimeout(() => URL.revokeObjectURL(url), 10_000);
}

async function download(kind, path, request, name, answer) {
  // JSON: the answer on screen. CSV and JointTrajectory: the same request again, answered by
  // Accept or by `format` (the service computes it anew; a plan comes out the same).
  const spec = DOWNLOADS[kind];
  const filename = name + spec.suffix;
  if (kind === "json") {
    saveFile(new Blob([JSON.stringify(answer)], {type: "application/json"}), filename);
    setStatus(`Saved ${filename}`);
    return;
  }
  const body = spec.format ? {...request, format: spec.format} : request;
  setStatus(`Downloading ${filename}…`);
  try {
    const response = await send("POST", path, body, `Download ${spec.label} (${name})`, spec.accept);
    saveFile(await response.blob(), filename);
    setStatus(`Downloaded ${filename}`);
  } catch (exc) {
    showErrors([exc]);
    setStatus("");
  }
}

function downloadLinks(path, request, name, answer) {
  // "download: CSV · JointTrajectory · JSON" for a plan or a simulation.
  const box = document.createElement("div");
  box.className = "downloads";
  box.append("download: ");
  Object.entries(DOWNLOADS).forEach(([kind, spec], i) => {
    if (i) box.append(" · ");
    const link = document.createElement("a");
    link.href = "#";
    link.textContent = spec.label;
    link.dataset.download = kind;
    link.addEventListener("click", (event) => {
      event.preventDefault();
      event.stopPropagation();
      download(kind, path, request, name, answer);
    });
    box.appendChild(link);
  });
  return box;
}

// ---------------------------------------------------------------------------------------------
// Errors and status

function formatValue(value) {
  if (value === null || value === undefined) return null;
  if (typeof value === "number") return String(+value.toPrecision(6));
  if (Array.isArray(value)) return "[" + value.map(formatValue).join(", ") + "]";
  return typeof value === "string" ? value : JSON.stringify(value);
}

function showErrors(errors) {
  const box = $("error");
  box.replaceChildren();
  if (!errors.length) { box.hidden = true; return; }
  for (const exc of errors) {
    const err = exc.error || {code: "error", message: String(exc.message || exc)};
    const h = document.createElement("h3");
    h.textContent = `${exc.context || "Request"} failed` +
      (exc.status ? ` (HTTP ${exc.status}, ${err.code})` : ` (${err.code})`);
    const p = document.createElement("p");
    p.className = "message";
    p.textContent = err.message;
    box.append(h, p);
    const dl = document.createElement("dl");
    for (const [name, label] of [["field", "field"], ["value", "value"], ["limit", "limit"]]) {
      const text = formatValue(err[name]);
      if (text === null) continue;
      const dt = document.createElement("dt"); dt.textContent = label;
      const dd = document.createElement("dd"); dd.textContent = text;
      dl.append(dt, dd);
    }
    if (dl.children.length) box.append(dl);
  }
  box.hidden = false;
}

function setStatus(text) { $("status").textContent = text; }

// ---------------------------------------------------------------------------------------------
// Small SVG helpers

function el(name, attrs = {}, parent = null) {
  const node = document.createElementNS(SVG_NS, name);
  for (const [k, v] of Object.entries(attrs)) node.setAttribute(k, v);
  if (parent) parent.appendChild(node);
  return node;
}

function pathData(xs, ys, sx, sy) {
  const parts = [];
  for (let i = 0; i < xs.length; i++) {
    const X = sx(xs[i]), Y = sy(ys[i]);
    if (!Number.isFinite(X) || !Number.isFinite(Y)) continue;
    parts.push((parts.length ? "L" : "M") + X.toFixed(1) + " " + Y.toFixed(1));
  }
  return parts.join("");
}

function textWidth(node, fallback) {
  try { return node.getComputedTextLength() || fallback; } catch (exc) { return fallback; }
}

function niceTicks(lo, hi, count) {
  const span = hi - lo;
  if (!(span > 0)) return [lo];
  let step = Math.pow(10, Math.floor(Math.log10(span / count)));
  const ratio = span / count / step;
  if (ratio >= 7.5) step *= 10; else if (ratio >= 3.5) step *= 5; else if (ratio >= 1.5) step *= 2;
  const ticks = [];
  for (let v = Math.ceil(lo / step - 1e-9) * step; v <= hi + step * 1e-9; v += step) {
    ticks.push(Math.abs(v) < step * 1e-9 ? 0 : v);
  }
  return ticks;
}

function tickLabel(v, ticks) {
  const step = ticks.length > 1 ? Math.abs(ticks[1] - ticks[0]) : Math.abs(v) || 1;
  const digits = Math.max(0, Math.min(6, -Math.floor(Math.log10(step) + 1e-9)));
  return v.toFixed(digits).replace("-", "−");
}

// ---------------------------------------------------------------------------------------------
// Line plots

class Plot {
  // A line plot in its own SVG: title, axes labelled in SI units, optional limit lines, and a
  // cursor line at the animation time.
  constructor(container, {id, title, xLabel, yLabel}) {
    this.width = 420; this.height = 250;
    this.margin = {left: 60, right: 12, top: 28, bottom: 40};
    this.svg = el("svg", {class: "plot", id, viewBox: `0 0 ${this.width} ${this.height}`,
                          "data-title": title});
    container.appendChild(this.svg);
    this.title = title; this.xLabel = xLabel; this.yLabel = yLabel;
    this.cursor = null;
  }

  draw({series, hlines = [], xDomain = null}) {
    const svg = this.svg;
    svg.replaceChildren();
    const {left, right, bottom} = this.margin;
    let top = this.margin.top;
    const W = this.width - left - right;
    const title = el("text", {x: left, y: 17, class: "title"}, svg);
    title.textContent = this.title;
    // Legend: on the title's line when it fits, else a line of its own below it.
    const entries = [];
    for (const s of series.filter((s) => s.legend)) {
      const t = el("text", {x: 0, y: 17, "text-anchor": "end", class: "tick legend-entry",
                            style: `fill:${s.colour};font-weight:600`}, svg);
      t.textContent = s.legend;
      entries.push([t, textWidth(t, s.legend.length * 6.5)]);
    }
    const legendWidth = entries.reduce((sum, [, w]) => sum + w + 10, 0);
    const own = left + textWidth(title, this.title.length * 7.5) + 16 + legendWidth > left + W;
    if (own && entries.length) top += 14;
    let lx = left + W - 2;
    for (const [t, w] of entries.reverse()) {
      t.setAttribute("x", lx.toFixed(1));
      t.setAttribute("y", own ? 32 : 17);
      lx -= w + 10;
    }
    const H = this.height - top - bottom;

    let x0 = Infinity, x1 = -Infinity, y0 = Infinity, y1 = -Infinity;
    for (const s of series) {
      for (const v of s.x) { if (v < x0) x0 = v; if (v > x1) x1 = v; }
      for (const v of s.y) { if (v < y0) y0 = v; if (v > y1) y1 = v; }
    }
    for (const h of hlines) { y0 = Math.min(y0, h.y); y1 = Math.max(y1, h.y); }
    if (xDomain) { x0 = xDomain[0]; x1 = xDomain[1]; }
    if (!Number.isFinite(x0) || !Number.isFinite(y0)) {
      el("text", {x: left + W / 2, y: top + H / 2, "text-anchor": "middle", class: "empty"}, svg)
        .textContent = "no data";
      this.scale = null;
      return;
    }
    if (!(x1 > x0)) x1 = x0 + 1;
    if (!(y1 > y0)) { const pad = Math.abs(y0) * 0.1 || 1e-3; y0 -= pad; y1 += pad; }
    const pad = (y1 - y0) * 0.06; y0 -= pad; y1 += pad;
    const sx = (v) => left + (v - x0) / (x1 - x0) * W;
    const sy = (v) => top + H - (v - y0) / (y1 - y0) * H;
    this.scale = {sx, x0, x1, top, H};

    const grid = el("g", {class: "grid"}, svg);
    const xticks = niceTicks(x0, x1, 6), yticks = niceTicks(y0, y1, 5);
    for (const v of xticks) {
      el("line", {x1: sx(v), x2: sx(v), y1: top, y2: top + H}, grid);
      el("text", {x: sx(v), y: top + H + 14, "text-anchor": "middle", class: "tick"}, svg)
        .textContent = tickLabel(v, xticks);
    }
    for (const v of yticks) {
      el("line", {x1: left, x2: left + W, y1: sy(v), y2: sy(v)}, grid);
      el("text", {x: left - 5, y: sy(v) + 3.5, "text-anchor": "end", class: "tick"}, svg)
        .textContent = tickLabel(v, yticks);
    }
    el("rect", {x: left, y: top, width: W, height: H, fill: "none", class: "axis"}, svg);
    el("text", {x: left + W / 2, y: this.height - 6, "text-anchor": "middle", class: "label"}, svg)
      .textContent = this.xLabel;
    el("text", {x: 13, y: top + H / 2, "text-anchor": "middle", class: "label",
                transform: `rotate(-90 13 ${top + H / 2})`}, svg).textContent = this.yLabel;

    const clipId = this.svg.id + "-clip";
    const defs = el("defs", {}, svg);
    el("rect", {x: left, y: top, width: W, height: H}, el("clipPath", {id: clipId}, defs));
    const plotArea = el("g", {"clip-path": `url(#${clipId})`}, svg);
    for (const h of hlines) {
      el("line", {x1: left, x2: left + W, y1: sy(h.y), y2: sy(h.y), stroke: h.colour || LIMIT_COLOUR,
                  "stroke-width": 1.3, "stroke-dasharray": h.dash || "6 4",
                  class: h.cls || "limit-line", "data-value": h.y}, plotArea);
    }
    for (const s of series) {
      const attrs = {d: pathData(s.x, s.y, sx, sy), fill: "none", stroke: s.colour,
                     "stroke-width": s.width || 1.7, "stroke-linejoin": "round",
                     class: "series", "data-label": s.label || "", "data-points": s.x.length};
      if (s.dash) attrs["stroke-dasharray"] = s.dash;
      el("path", attrs, plotArea);
    }
    this.cursor = el("line", {class: "cursor", x1: left, x2: left, y1: top, y2: top + H}, svg);
    this.setCursor(state.t);
  }

  setCursor(t) {
    if (!this.cursor || !this.scale) return;
    const {sx, x0, x1} = this.scale;
    const X = sx(Math.min(Math.max(t, x0), x1));
    this.cursor.setAttribute("x1", X.toFixed(1));
    this.cursor.setAttribute("x2", X.toFixed(1));
  }
}

// ---------------------------------------------------------------------------------------------
// Controls

function fillMethods() {
  const box = $("methods");
  for (const method of METHODS) {
    const label = document.createElement("label");
    const input = document.createElement("input");
    input.type = "checkbox"; input.value = method; input.id = `method-${method}`;
    input.checked = method === "toppra";
    const swatch = document.createElement("span");
    swatch.className = "swatch"; swatch.style.background = METHOD_COLOURS[method];
    label.append(input, swatch, document.createTextNode(method));
    box.appendChild(label);
  }
}

function selectedMethods() {
  return METHODS.filter((m) => $(`method-${m}`).checked);
}

function showSource() {
  const source = $("path-source").value;
  for (const div of document.querySelectorAll(".source")) div.hidden = div.dataset.source !== source;
}

function setNumber(id, value, digits = 4) { $(id).value = String(+(+value).toFixed(digits)); }

function loadPathIntoForms(path) {
  // A scenario's path as a starting point for the editable forms.
  if (!path) return;
  $("path-json").value = JSON.stringify(path, null, 1);
  if (path.kind === "levelling") {
    setNumber("lev-start-x", path.start[0]); setNumber("lev-start-y", path.start[1]);
    setNumber("lev-end-x", path.end[0]); setNumber("lev-end-y", path.end[1]);
    setNumber("lev-psi", path.bucket_angle / DEG, 2);
  } else if (path.kind === "digging") {
    setNumber("dig-start-x", path.start[0]); setNumber("dig-start-y", path.start[1]);
    setNumber("dig-end-x", path.end[0]); setNumber("dig-end-y", path.end[1]);
    setNumber("dig-depth", path.depth);
    setNumber("dig-psi-start", path.bucket_angle[0] / DEG, 2);
    setNumber("dig-psi-end", path.bucket_angle[1] / DEG, 2);
  }
}

function scenarioChanged() {
  const scenario = state.scenarios.find((s) => s.name === $("scenario").value);
  $("scenario-description").textContent = scenario ? scenario.description : "";
  if (scenario) loadPathIntoForms(scenario.request.path);
}

function numberField(id, label) {
  const raw = $(id).value.trim();
  const value = Number(raw);
  if (raw === "" || !Number.isFinite(value)) {
    throw new ApiError(0, {code: "input", message: `${label}: give a number`, field: id, value: raw},
                       "Input");
  }
  return value;
}

function pathFromForm() {
  // {scenario} or {path} of the request, and the path itself (for the reference drawing).
  const source = $("path-source").value;
  if (source === "scenario") {
    const scenario = state.scenarios.find((s) => s.name === $("scenario").value);
    if (!scenario) throw new ApiError(0, {code: "input", message: "no scenario chosen"}, "Input");
    return {fields: {scenario: scenario.name}, path: scenario.request.path,
            machine: scenario.request.machine};
  }
  let path;
  if (source === "levelling") {
    path = {kind: "levelling",
            start: [numberField("lev-start-x", "start x"), numberField("lev-start-y", "start y")],
            end: [numberField("lev-end-x", "end x"), numberField("lev-end-y", "end y")],
            bucket_angle: numberField("lev-psi", "bucket angle") * DEG};
  } else if (source === "digging") {
    path = {kind: "digging",
            start: [numberField("dig-start-x", "start x"), numberField("dig-start-y", "start y")],
            end: [numberField("dig-end-x", "end x"), numberField("dig-end-y", "end y")],
            depth: numberField("dig-depth", "depth"),
            bucket_angle: [numberField("dig-psi-start", "bucket angle at start") * DEG,
                           numberField("dig-psi-end", "bucket angle at end") * DEG]};
  } else {
    try {
      path = JSON.parse($("path-json").value);
    } catch (exc) {
      throw new ApiError(0, {code: "input", message: `the JSON path does not parse: ${exc.message}`,
                             field: "path"}, "Input");
    }
    if (path && path.path && !path.kind) path = path.path;  // a whole request pasted
  }
  return {fields: {path}, path};
}

function baseRequest() {
  const {fields, path} = pathFromForm();
  const request = {machine: $("machine").value || undefined, ...fields};
  const duration = $("duration").value.trim();
  if (duration !== "") request.duration = numberField("duration", "duration");
  request.sample_time = numberField("sample-time", "sample time");
  return {request, path};
}

function referencePath(path) {
  // The requested tooth path from its parameters (line, parabola, polyline); null when only the
  // plan itself gives it (joint paths, splines).
  if (!path || typeof path !== "object") return null;
  if (path.kind === "levelling" && path.start && path.end) {
    return {x: [path.start[0], path.end[0]], y: [path.start[1], path.end[1]]};
  }
  if (path.kind === "digging" && path.start && path.end) {
    const x = [], y = [];
    for (let i = 0; i <= 100; i++) {
      const u = i / 100;
      x.push(path.start[0] + u * (path.end[0] - path.start[0]));
      y.push(path.start[1] + u * (path.end[1] - path.start[1]) - 4 * path.depth * u * (1 - u));
    }
    return {x, y};
  }
  if (path.kind === "cartesian" && path.interpolation === "segments" && Array.isArray(path.waypoints)) {
    return {x: path.waypoints.map((w) => w[0]), y: path.waypoints.map((w) => w[1])};
  }
  return null;
}

// ---------------------------------------------------------------------------------------------
// Planning

function subsample(count, most) {
  if (count <= most) return Array.from({length: count}, (_, i) => i);
  const idx = [];
  for (let k = 0; k < most; k++) idx.push(Math.round(k * (count - 1) / (most - 1)));
  return idx;
}

async function framesFor(plan) {
  // Pins of the arm at up to MAX_FRAMES instants of the plan, from the server.
  const t = plan.t;
  const idx = subsample(t.length, MAX_FRAMES);
  const joints = {};
  for (const j of JOINTS) joints[j] = idx.map((i) => plan.joints[j].angle[i]);
  const answer = await api("POST", "/kinematics", {machine: plan.machine, joints, points: true},
                           `Kinematics (${plan.summary.method})`);
  if (!answer.points) {
    throw new ApiError(0, {code: "no_points", message: "the service did not answer the pin positions (POST /kinematics \"points\")"}, "Kinematics");
  }
  return {t: idx.map((i) => t[i]), points: answer.points, bucketAngle: answer.tip.bucket_angle};
}

async function planAll() {
  const generation = ++state.generation;
  showErrors([]);
  let base;
  try {
    base = baseRequest();
  } catch (exc) {
    showErrors([exc]);
    setBusy(false);
    return;
  }
  const methods = selectedMethods();
  if (!methods.length) {
    showErrors([new ApiError(0, {code: "input", message: "tick at least one method"}, "Input")]);
    setBusy(false);
    return;
  }
  setBusy(true, `Planning ${methods.join(", ")}…`);
  const outcomes = await Promise.all(methods.map(async (method) => {
    const request = {...base.request, method};
    try {
      const response = await api("POST", "/plan", request, `Plan (${method})`);
      const frames = await framesFor(response);
      return {method, request, response, frames};
    } catch (exc) {
      return {method, failure: exc};
    }
  }));
  if (generation !== state.generation) return;
  const plans = outcomes.filter((o) => !o.failure);
  const failures = outcomes.filter((o) => o.failure).map((o) => o.failure);
  showErrors(failures);
  if (!plans.length && state.plans.length) {
    // Nothing planned: keep what is on screen (the previous plans and their simulation).
    setBusy(false, `Plan failed; still showing ${state.plans.map((p) => p.method).join(", ")}`);
    return;
  }
  state.plans = plans;
  state.simulation = null;
  $("sim-section").hidden = true;
  state.active = plans.length ? plans[0].method : null;
  const first = plans[0];
  const parametric = referencePath(base.path);
  // Tip-space requests draw their path; a joint path requested no tooth path, so none is drawn.
  const tipSpace = base.path && base.path.kind !== "joint";
  state.reference = parametric ||
    (first && tipSpace ? {x: first.response.tip.x, y: first.response.tip.y} : null);
  state.referenceLabel = parametric ? "requested path"
    : `requested path (${first ? first.method : ""} plan's tip samples)`;
  state.duration = Math.max(0, ...plans.map((p) => p.response.summary.duration));
  state.t = 0;
  stop();
  renderAll();
  setBusy(false, plans.length ? `Planned ${plans.map((p) => p.method).join(", ")}` : "");
}

function setBusy(busy, text) {
  // data-busy and data-done (a count of finished actions) let scripts and tests wait on the page.
  document.body.dataset.busy = busy ? "1" : "0";
  if (!busy) document.body.dataset.done = String(Number(document.body.dataset.done || 0) + 1);
  $("plan-button").disabled = busy;
  $("simulate-button").disabled = busy || !state.plans.length;
  if (text !== undefined) setStatus(text);
}

function activePlan() { return state.plans.find((p) => p.method === state.active) || null; }

function renderAll() {
  renderSummary();
  renderLegend();
  buildArmView();
  renderPlanPlots();
  const slider = $("time-slider");
  slider.max = String(state.duration || 1);
  slider.value = "0";
  slider.disabled = !state.plans.length;
  $("play-button").disabled = !state.plans.length;
  $("simulate-button").disabled = !state.plans.length;
  setTime(0);
}

function fmt(v, digits = 3) { return Number.isFinite(v) ? v.toFixed(digits) : "–"; }

function renderSummary() {
  const box = $("plan-summary");
  box.replaceChildren();
  if (!state.plans.length) {
    box.innerHTML = '<p class="hint">No plan.</p>';
    return;
  }
  for (const plan of state.plans) {
    const s = plan.response.summary;
    const card = document.createElement("div");
    card.className = "plan-card" + (plan.method === state.active ? " active" : "");
    card.dataset.method = plan.method;
    card.style.borderLeftColor = METHOD_COLOURS[plan.method];
    const peaks = (key) => JOINTS.map((j) => `<td>${fmt(s.cylinders[j][key], 2)}</td>`).join("");
    card.innerHTML = `
      <div class="name"><input type="radio" name="active-plan" ${plan.method === state.active ? "checked" : ""}
           aria-label="show ${plan.method}"> ${plan.method}
           <span class="duration" data-duration="${s.duration}">T = ${fmt(s.duration)} s</span></div>
      <div class="muted">${s.shortest_duration == null ? "" : `shortest ${fmt(s.shortest_duration)} s · `}${s.sample_count} samples at ${fmt(s.sample_time * 1000, 1)} ms${s.max_path_error == null ? "" : ` · path error ${s.max_path_error.toExponential(1)} m`}</div>
      <table>
        <tr><th>peak rod</th><th>boom</th><th>stick</th><th>bucket</th></tr>
        <tr><td>speed (m/s)</td>${peaks("peak_speed")}</tr>
        <tr><td>acc. (m/s²)</td>${peaks("peak_acceleration")}</tr>
      </table>`;
    card.appendChild(downloadLinks("/plan", plan.request, `plan-${plan.method}`, plan.response));
    card.addEventListener("click", () => setActive(plan.method));
    box.appendChild(card);
  }
  const note = document.createElement("p");
  note.className = "hint";
  const c = state.plans[0].response.summary.cylinders;
  note.textContent = `Limits: rod speed ${JOINTS.map((j) => fmt(c[j].max_speed, 2)).join(" / ")} m/s, ` +
    `acceleration ${JOINTS.map((j) => fmt(c[j].max_acceleration, 2)).join(" / ")} m/s² ` +
    "(boom / stick / bucket). Click a plan to show it in the arm view.";
  box.appendChild(note);
}

function setActive(method) {
  if (method === state.active) return;
  state.active = method;
  state.simulation = null;
  $("sim-section").hidden = true;
  renderSummary();
  renderLegend();
  buildArmView();
  renderPlanPlots();
  setTime(state.t);
}

function renderLegend() {
  const box = $("arm-legend");
  box.replaceChildren();
  const add = (colour, text, dash) => {
    const span = document.createElement("span");
    span.innerHTML = `<svg width="22" height="10"><line x1="1" y1="5" x2="21" y2="5" stroke="${colour}" stroke-width="${dash ? 4 : 2.5}" ${dash ? `stroke-dasharray="${dash}"` : ""}/></svg>`;
    span.appendChild(document.createTextNode(text));
    box.appendChild(span);
  };
  if (!state.plans.length) return;
  if (state.reference) add("#9aa5b1", state.referenceLabel, "5 3");
  if (state.simulation) add("#e65100", "simulated tooth path", "2 3");
  for (const plan of state.plans) {
    add(METHOD_COLOURS[plan.method],
        `${plan.method} tooth path, ${fmt(plan.response.summary.duration)} s` +
        (plan.method === state.active ? " (arm)" : ""));
  }
}

// ---------------------------------------------------------------------------------------------
// Arm view

function buildArmView() {
  const svg = $("arm-view");
  svg.replaceChildren();
  const plan = activePlan();
  if (!plan || !state.machine) {
    el("text", {x: 480, y: 280, "text-anchor": "middle", fill: "#999", "font-size": 16,
                id: "arm-hint"}, svg)
      .textContent = state.generation ? `No plan: see the message ${whereIs($("error"), svg)}.`
                                      : "Choose a path and press Plan.";
    state.view = null;
    $("pose-readout").textContent = "";
    return;
  }
  const ground = -state.machine.o1_height;
  // Fixed bounds: every pin of every frame of every plan, the requested path and the ground.
  let x0 = -0.6, x1 = 0.6, y0 = ground - 0.2, y1 = 0.6;
  const grow = (xs, ys) => {
    for (const v of xs) { x0 = Math.min(x0, v); x1 = Math.max(x1, v); }
    for (const v of ys) { y0 = Math.min(y0, v); y1 = Math.max(y1, v); }
  };
  for (const p of state.plans) for (const pin of Object.values(p.frames.points)) grow(pin.x, pin.y);
  if (state.reference) grow(state.reference.x, state.reference.y);
  const W = 960, H = 560, pad = 36;
  const scale = Math.min((W - 2 * pad) / (x1 - x0), (H - 2 * pad) / (y1 - y0));
  const cx = (x0 + x1) / 2, cy = (y0 + y1) / 2;
  const X = (x) => W / 2 + (x - cx) * scale;
  const Y = (y) => H / 2 - (y - cy) * scale;
  state.view = {X, Y, scale};
  const wx0 = cx - W / 2 / scale, wx1 = cx + W / 2 / scale;
  const wy0 = cy - H / 2 / scale, wy1 = cy + H / 2 / scale;

  // Metre grid; its labels go on top of everything (drawn last).
  const grid = el("g", {stroke: "#e9edf1", "stroke-width": 1}, svg);
  const gx = niceTicks(wx0, wx1, 10), gy = niceTicks(wy0, wy1, 6);
  for (const v of gx) el("line", {x1: X(v), x2: X(v), y1: 0, y2: H}, grid);
  for (const v of gy) el("line", {x1: 0, x2: W, y1: Y(v), y2: Y(v)}, grid);
  // Ground (y = -O1 height) and soil.
  el("rect", {x: 0, y: Y(ground), width: W, height: Math.max(0, H - Y(ground)), fill: "#efe6d6",
              opacity: 0.75}, svg);
  el("line", {x1: 0, x2: W, y1: Y(ground), y2: Y(ground), stroke: "#8d6e4a", "stroke-width": 2,
              class: "ground"}, svg);
  // The machine behind O1: a sketch for orientation, not to any data sheet.
  const base = el("g", {class: "machine", fill: "#d5dae0", stroke: "#98a2ac", "stroke-width": 1.5}, svg);
  const poly = (pts, attrs, parent) => el("polygon", {points: pts.map(([x, y]) => `${X(x).toFixed(1)},${Y(y).toFixed(1)}`).join(" "), ...attrs}, parent);
  poly([[-3.0, ground + 0.04], [0.0, ground + 0.04], [0.3, ground + 0.34], [0.0, ground + 0.64],
        [-3.0, ground + 0.64], [-3.3, ground + 0.34]], {}, base);
  poly([[-3.1, ground + 0.72], [0.2, ground + 0.72], [0.2, -0.25], [-0.3, 0.2], [-3.1, 0.2]], {}, base);
  poly([[-1.7, 0.2], [-0.45, 0.2], [-0.65, 1.3], [-1.7, 1.3]], {fill: "#e4e9ee"}, base);
  el("text", {x: W - 8, y: Y(ground) + 16, "text-anchor": "end", "font-size": 12, fill: "#8d6e4a"},
     svg).textContent = `ground, y = ${fmt(ground, 2)} m`;

  // Where the tooth can be at the shown bucket angle (the service's region; set by drawArm()).
  const workspace = el("path", {id: "workspace", d: "", fill: "#2e7d32", "fill-opacity": 0.08,
                                stroke: "#2e7d32", "stroke-opacity": 0.45, "stroke-width": 1.2,
                                "stroke-dasharray": "4 3", "fill-rule": "nonzero"}, svg);
  el("text", {x: W / 2, y: 18, "text-anchor": "middle", "font-size": 12, fill: "#2e7d32"}, svg)
    .textContent = "green: where the tooth can reach at this bucket angle";
  // Requested path, tooth paths (full, faint) and the traced part of the shown plan.
  if (state.reference) {
    el("path", {d: pathData(state.reference.x, state.reference.y, X, Y), fill: "none",
                stroke: "#9aa5b1", "stroke-width": 6, "stroke-dasharray": "10 6",
                "stroke-linecap": "round", class: "reference-path"}, svg);
  }
  const traces = el("g", {class: "traces"}, svg);
  state.traceNodes = {};
  for (const p of state.plans) {
    const tip = p.frames.points.tip;
    el("path", {d: pathData(tip.x, tip.y, X, Y), fill: "none", stroke: METHOD_COLOURS[p.method],
                "stroke-width": 1.2, opacity: 0.55, class: "planned-tip-path",
                "data-method": p.method}, traces);
    state.traceNodes[p.method] = el("path", {d: "", fill: "none", stroke: METHOD_COLOURS[p.method],
                                             "stroke-width": 3, "stroke-linecap": "round",
                                             class: "tip-trace", "data-method": p.method}, traces);
  }
  // After a simulation: where the simulated tooth went (forward kinematics of the simulated
  // joints, computed by the service), against the plan.
  if (state.simulation) {
    const tip = state.simulation.tip;
    el("path", {d: pathData(tip.actual_x, tip.actual_y, X, Y), fill: "none", stroke: "#e65100",
                "stroke-width": 1.6, "stroke-dasharray": "2 3", class: "simulated-tip-path"},
       traces);
  }
  // Tooth tips of the other plans as dots, so a comparison shows who is where.
  state.tipDots = {};
  for (const p of state.plans) {
    if (p.method === state.active) continue;
    state.tipDots[p.method] = el("circle", {r: 5, fill: METHOD_COLOURS[p.method], stroke: "#fff",
                                            "stroke-width": 1.5, class: "tip-dot",
                                            "data-method": p.method}, svg);
  }

  // The arm: bodies, cylinders, rocker and link, pins. Coordinates set by drawArm().
  const arm = el("g", {id: "arm", "stroke-linejoin": "round"}, svg);
  const nodes = {};
  nodes.boom = el("polygon", {id: "arm-boom", fill: "#f2b705", stroke: "#7a5c00", "stroke-width": 2}, arm);
  nodes.stick = el("polygon", {id: "arm-stick", fill: "#e0a800", stroke: "#6b5000", "stroke-width": 2}, arm);
  nodes.bucket = el("path", {id: "arm-bucket", fill: "#5d6770", stroke: "#2c3238", "stroke-width": 2}, arm);
  const cyl = state.machine.cylinders;
  for (const j of JOINTS) {
    const bore = Math.max(3, cyl[j].bore * scale), rod = Math.max(2, cyl[j].rod * scale);
    nodes[`${j}-rod`] = el("line", {id: `cyl-${j}-rod`, stroke: "#c9ced3", "stroke-width": rod,
                                    "stroke-linecap": "round", class: "cylinder-rod"}, arm);
    nodes[`${j}-barrel`] = el("line", {id: `cyl-${j}-barrel`, stroke: "#3d464f", "stroke-width": bore,
                                       "stroke-linecap": "round", class: "cylinder-barrel"}, arm);
  }
  nodes.rocker = el("line", {id: "arm-rocker", stroke: "#444c54", "stroke-width": 5, "stroke-linecap": "round"}, arm);
  nodes.link = el("line", {id: "arm-link", stroke: "#444c54", "stroke-width": 5, "stroke-linecap": "round"}, arm);
  nodes.pins = {};
  for (const name of Object.keys(plan.frames.points)) {
    if (name === "tip") continue;
    nodes.pins[name] = el("circle", {r: 4, fill: "#fff", stroke: "#222", "stroke-width": 1.5,
                                     class: "pin", "data-pin": name}, arm);
  }
  nodes.tip = el("circle", {id: "arm-tip", r: 5.5, fill: METHOD_COLOURS[plan.method], stroke: "#fff",
                            "stroke-width": 1.5, class: "pin", "data-pin": "tip"}, arm);
  nodes.labels = el("g", {class: "pin-labels", "font-size": 11, fill: "#222", stroke: "#fff",
                          "stroke-width": 3, "paint-order": "stroke"}, arm);
  for (const name of Object.keys(nodes.pins)) {
    nodes.pins[name].label = el("text", {"data-pin": name}, nodes.labels);
    nodes.pins[name].label.textContent = name;
  }
  // Scale bar.
  const bar = el("g", {id: "scale-bar", "data-metres": 1}, svg);
  el("line", {x1: W - 30 - scale, x2: W - 30, y1: 24, y2: 24, stroke: "#333", "stroke-width": 3,
              class: "scale-line"}, bar);
  el("text", {x: W - 30 - scale / 2, y: 17, "text-anchor": "middle", "font-size": 12}, bar).textContent = "1 m";
  // Axis labels last, so nothing (the bucket at the bottom edge) hides them; a white halo keeps
  // them legible over the arm.
  const labels = el("g", {id: "axis-labels", "font-size": 11, fill: "#5d6770", stroke: "#fff",
                          "stroke-width": 3, "paint-order": "stroke"}, svg);
  for (const v of gx) {
    el("text", {x: X(v) + 3, y: H - 5}, labels).textContent = `${tickLabel(v, gx)} m`;
  }
  for (const v of gy) {
    el("text", {x: 4, y: Y(v) - 3}, labels).textContent = `${tickLabel(v, gy)} m`;
  }
  nodes.workspace = workspace;
  state.armNodes = nodes;
}

function whereIs(node, from) {
  // Where node is seen from the element "from": on the left in the wide layout, above in the
  // narrow one (one column).
  const a = node.getBoundingClientRect(), b = from.getBoundingClientRect();
  if (a.right <= b.left) return "on the left";
  if (a.bottom <= b.top) return "above";
  if (a.top >= b.bottom) return "below";
  return "on the right";
}

function workspaceFor(machine, bucketAngle) {
  // The reachable tip region at this bucket angle, computed by the service (the library's
  // planning.kinematics.workspace); one request per rounded angle.
  const psi = Math.round(bucketAngle / WORKSPACE_STEP) * WORKSPACE_STEP;
  const key = `${machine} ${psi.toFixed(2)}`;
  if (!state.workspaces.has(key)) {
    const query = `/machines/${encodeURIComponent(machine)}/workspace?bucket_angle=${psi.toFixed(2)}`;
    state.workspaces.set(key, api("GET", query, undefined, "Workspace").catch((exc) => {
      state.workspaces.delete(key);
      throw exc;
    }));
  }
  return state.workspaces.get(key);
}

function drawWorkspace(plan, k) {
  const node = state.armNodes && state.armNodes.workspace;
  if (!node) return;
  const bucketAngle = plan.frames.bucketAngle[k];
  const wanted = workspaceFor(plan.machine || state.machine.id, bucketAngle);
  node.wanted = wanted;
  wanted.then((answer) => {
    if (node.wanted !== wanted || !state.view) return;
    const {X, Y} = state.view;
    node.setAttribute("d", answer.outlines.map((o) => pathData(o.x, o.y, X, Y) + " Z").join(" "));
    node.dataset.bucketAngle = String(answer.bucket_angle);
    node.dataset.points = String(answer.outlines.reduce((n, o) => n + o.x.length, 0));
  }).catch((exc) => showErrors([exc]));
}

function frameIndex(frames, t) {
  // The last frame at or before t (frames are the plan's own samples, subsampled).
  const ts = frames.t;
  if (t <= ts[0]) return 0;
  if (t >= ts[ts.length - 1]) return ts.length - 1;
  let lo = 0, hi = ts.length - 1;
  while (hi - lo > 1) { const mid = (lo + hi) >> 1; if (ts[mid] <= t) lo = mid; else hi = mid; }
  return (t - ts[lo] < ts[hi] - t) ? lo : hi;
}

function drawArm(t) {
  const plan = activePlan();
  if (!plan || !state.view || !state.armNodes) return;
  const {X, Y} = state.view;
  const k = frameIndex(plan.frames, t);
  const P = plan.frames.points;
  const at = (name) => [X(P[name].x[k]), Y(P[name].y[k])];
  const pts = (...names) => names.map((n) => at(n).map((v) => v.toFixed(1)).join(",")).join(" ");
  const n = state.armNodes;
  n.boom.setAttribute("points", pts("O1", "A2", "O2", "B1"));
  n.stick.setAttribute("points", pts("O2", "B2", "C1", "C3", "O3"));
  n.bucket.setAttribute("d", bucketShape(at("O3"), at("C4"), at("tip")));
  const line = (node, a, b) => {
    node.setAttribute("x1", a[0].toFixed(1)); node.setAttribute("y1", a[1].toFixed(1));
    node.setAttribute("x2", b[0].toFixed(1)); node.setAttribute("y2", b[1].toFixed(1));
  };
  const cylinderPins = {boom: ["A1", "A2"], stick: ["B1", "B2"], bucket: ["C1", "C2"]};
  for (const j of JOINTS) {
    const [a, b] = cylinderPins[j].map(at);
    line(n[`${j}-rod`], a, b);
    // The barrel: from the base pin, the fully retracted length less the rod eye (drawing only).
    const len = Math.hypot(b[0] - a[0], b[1] - a[1]) || 1;
    const barrel = Math.min(len, state.machine.cylinders[j].min_length * 0.92 * state.view.scale);
    line(n[`${j}-barrel`], a, [a[0] + (b[0] - a[0]) * barrel / len, a[1] + (b[1] - a[1]) * barrel / len]);
  }
  line(n.rocker, at("C3"), at("C2"));
  line(n.link, at("C2"), at("C4"));
  for (const [name, node] of Object.entries(n.pins)) {
    const [x, y] = at(name);
    node.setAttribute("cx", x.toFixed(1)); node.setAttribute("cy", y.toFixed(1));
    node.label.setAttribute("x", (x + 6).toFixed(1)); node.label.setAttribute("y", (y - 6).toFixed(1));
  }
  const tip = at("tip");
  n.tip.setAttribute("cx", tip[0].toFixed(1)); n.tip.setAttribute("cy", tip[1].toFixed(1));

  for (const p of state.plans) {
    const kp = frameIndex(p.frames, t);
    const tipP = p.frames.points.tip;
    state.traceNodes[p.method].setAttribute("d",
      pathData(tipP.x.slice(0, kp + 1), tipP.y.slice(0, kp + 1), X, Y));
    const dot = state.tipDots[p.method];
    if (dot) { dot.setAttribute("cx", X(tipP.x[kp]).toFixed(1)); dot.setAttribute("cy", Y(tipP.y[kp]).toFixed(1)); }
  }
  drawWorkspace(plan, k);
  const psi = plan.frames.bucketAngle[k] / DEG;
  $("pose-readout").textContent =
    `${plan.method}: tooth tip (${fmt(P.tip.x[k])}, ${fmt(P.tip.y[k])}) m, bucket angle ψ ${fmt(psi, 1)}°` +
    ` · rods ` + JOINTS.map((j) => `${j} ${fmt(interpolate(plan.response.t, plan.response.cylinders[j].displacement, t))} m`).join(", ");
}

function bucketShape(O3, C4, tip) {
  // A bucket outline through O3, C4 and the tooth tip: the back bulges on C4's side of O3->tip.
  const ux = tip[0] - O3[0], uy = tip[1] - O3[1];
  const L = Math.hypot(ux, uy) || 1;
  let vx = -uy / L, vy = ux / L;
  if ((C4[0] - O3[0]) * vx + (C4[1] - O3[1]) * vy < 0) { vx = -vx; vy = -vy; }
  const p = (a, b) => [O3[0] + ux * a + vx * L * b, O3[1] + uy * a + vy * L * b];
  const c1 = p(0.25, 0.62), c2 = p(0.95, 0.55), lip = p(0.55, -0.06);
  const f = (q) => q[0].toFixed(1) + " " + q[1].toFixed(1);
  return `M${f(O3)}L${f(C4)}C${f(c1)} ${f(c2)} ${f(tip)}Q${f(lip)} ${f(O3)}Z`;
}

function interpolate(ts, vs, t) {
  if (!ts.length) return NaN;
  if (t <= ts[0]) return vs[0];
  if (t >= ts[ts.length - 1]) return vs[vs.length - 1];
  let lo = 0, hi = ts.length - 1;
  while (hi - lo > 1) { const mid = (lo + hi) >> 1; if (ts[mid] <= t) lo = mid; else hi = mid; }
  const w = (t - ts[lo]) / (ts[hi] - ts[lo]);
  return vs[lo] + w * (vs[hi] - vs[lo]);
}

// ---------------------------------------------------------------------------------------------
// Plan plots

function renderPlanPlots() {
  const box = $("plan-plots");
  box.replaceChildren();
  state.planPlots = [];
  if (!state.plans.length) return;
  const xDomain = [0, state.duration];
  const rows = [
    {key: "displacement", name: "displacement", unit: "m"},
    {key: "velocity", name: "velocity", unit: "m/s", limit: "max_speed"},
    {key: "acceleration", name: "acceleration", unit: "m/s²", limit: "max_acceleration"},
  ];
  for (const row of rows) {
    for (const j of JOINTS) {
      const plot = new Plot(box, {id: `plot-${row.key}-${j}`,
                                  title: `${capital(j)} rod ${row.name}`,
                                  xLabel: "time t (s)", yLabel: `${row.name} (${row.unit})`});
      const series = state.plans.map((p) => ({
        x: p.response.t, y: p.response.cylinders[j][row.key], colour: METHOD_COLOURS[p.method],
        label: p.method, legend: state.plans.length > 1 ? p.method : null,
        width: p.method === state.active ? 2 : 1.5}));
      const hlines = [];
      if (row.limit) {
        const limits = new Set(state.plans.map((p) => p.response.summary.cylinders[j][row.limit]));
        for (const v of limits) {
          const cls = row.limit === "max_speed" ? "limit-line speed-limit" : "limit-line acceleration-limit";
          hlines.push({y: v, cls}, {y: -v, cls});
        }
      }
      plot.draw({series, hlines, xDomain});
      state.planPlots.push(plot);
    }
  }
}

function capital(s) { return s[0].toUpperCase() + s.slice(1); }

// ---------------------------------------------------------------------------------------------
// Time

function setTime(t) {
  state.t = Math.min(Math.max(t, 0), state.duration || 0);
  $("time-slider").value = String(state.t);
  $("time-readout").textContent = `t = ${state.t.toFixed(3)} s of ${fmt(state.duration)} s`;
  drawArm(state.t);
  for (const plot of state.planPlots) plot.setCursor(state.t);
  for (const plot of state.simPlots) plot.setCursor(state.t);
}

let lastFrame = null;

function tick(now) {
  if (!state.playing) return;
  if (lastFrame !== null) {
    const speed = Number($("speed").value) || 1;
    const t = state.t + (now - lastFrame) / 1000 * speed;
    if (t >= state.duration) { setTime(state.duration); stop(); return; }
    setTime(t);
  }
  lastFrame = now;
  requestAnimationFrame(tick);
}

function play() {
  if (!state.plans.length) return;
  if (state.t >= state.duration) setTime(0);
  state.playing = true;
  lastFrame = null;
  $("play-button").textContent = "❚❚ Pause";
  requestAnimationFrame(tick);
}

function stop() {
  state.playing = false;
  $("play-button").textContent = "▶ Play";
}

// ---------------------------------------------------------------------------------------------
// Simulation

function simulateRequest(plan) {
  const request = {plan: plan.request};
  const controller = $("controller").value;
  if (controller === "none") request.controller = {kind: "none"};
  else request.controller = {kind: "pid", gains: controller.split(":")[1]};
  const payload = $("payload").value.trim();
  if (payload !== "") request.payload = numberField("payload", "payload");
  if ($("soil").value) request.soil = {category: $("soil").value};
  return request;
}

async function simulate() {
  const plan = activePlan();
  if (!plan) return;
  const generation = state.generation;
  showErrors([]);
  let request;
  try { request = simulateRequest(plan); } catch (exc) { showErrors([exc]); setBusy(false); return; }
  setBusy(true, `Simulating ${plan.method}…`);
  try {
    const answer = await api("POST", "/simulate", request, `Simulate (${plan.method})`);
    if (generation !== state.generation || plan !== activePlan()) { setBusy(false, ""); return; }
    state.simulation = answer;
    state.simulationRequest = request;
    renderSimulation(plan);
    setBusy(false, `Simulated ${plan.method}`);
  } catch (exc) {
    showErrors([exc]);
    setBusy(false, "");
  }
}

function renderSimulation(plan) {
  const sim = state.simulation;
  const s = sim.summary;
  $("sim-section").hidden = false;
  renderLegend();
  buildArmView();
  $("sim-title").textContent = `(${plan.method}, ${s.controller}, ${s.actuator})`;
  const mm = (v) => fmt(v * 1000, 3);
  const yes = (b) => b ? '<span class="warn">yes</span>' : "no";
  const rows = JOINTS.map((j) => {
    const c = s.cylinders[j];
    return `<tr><td>${j}</td><td>${mm(c.max_abs_error)}</td><td>${mm(c.rms_error)}</td>
      <td>${fmt(c.peak_force / 1000, 1)}</td><td>${fmt(c.peak_pressure / 1e6, 2)}</td>
      <td>${yes(c.valve_saturated)}</td><td>${yes(c.relief_opened)}</td><td>${fmt(c.oil_column_hz, 2)}</td></tr>`;
  }).join("");
  $("sim-summary").innerHTML = `
    <div class="facts">
      <span>tip peak error x / y: <b>${mm(s.tip_max_abs_error_x)} / ${mm(s.tip_max_abs_error_y)} mm</b></span>
      <span>tip RMS error x / y: ${mm(s.tip_rms_error_x)} / ${mm(s.tip_rms_error_y)} mm</span>
      <span>saturated: ${yes(s.saturated)}</span>
      <span>oil-column modes: ${s.oil_column_coupled_hz.map((v) => fmt(v, 1)).join(" / ")} Hz</span>
      <span>simulated ${fmt(s.simulated_time)} s in ${fmt(s.wall_time * 1000, 0)} ms (${fmt(s.real_time_factor, 1)}× real time, ${s.plant_steps} plant steps)</span>
    </div>
    <table id="sim-table">
      <thead><tr><th>cylinder</th><th>peak |error| (mm)</th><th>RMS error (mm)</th><th>peak force (kN)</th>
        <th>peak pressure (MPa)</th><th>valve saturated</th><th>relief opened</th><th>oil column (Hz)</th></tr></thead>
      <tbody>${rows}</tbody>
    </table>`;
  $("sim-summary").appendChild(downloadLinks("/simulate", state.simulationRequest,
                                             `simulation-${plan.method}`, sim));

  const box = $("sim-plots");
  box.replaceChildren();
  state.simPlots = [];
  const t = sim.t;
  const xDomain = [0, Math.max(t[t.length - 1] || 0, state.duration)];
  for (const j of JOINTS) {
    const plot = new Plot(box, {id: `sim-displacement-${j}`, title: `${capital(j)} rod: desired vs actual`,
                                xLabel: "time t (s)", yLabel: "displacement (m)"});
    plot.draw({xDomain, series: [
      {x: t, y: sim.cylinders[j].desired, colour: "#8a949e", width: 3, dash: "7 4", label: "desired", legend: "desired"},
      {x: t, y: sim.cylinders[j].actual, colour: JOINT_COLOURS[j], width: 1.7, label: "actual", legend: "actual"},
    ]});
    state.simPlots.push(plot);
  }
  const rodErrors = new Plot(box, {id: "sim-rod-errors", title: "Rod tracking errors",
                                   xLabel: "time t (s)", yLabel: "desired − actual (mm)"});
  rodErrors.draw({xDomain, series: JOINTS.map((j) => ({
    x: t, y: sim.cylinders[j].error.map((v) => v * 1000), colour: JOINT_COLOURS[j], label: j, legend: j}))});
  state.simPlots.push(rodErrors);
  const tipErrors = new Plot(box, {id: "sim-tip-errors", title: "Tooth tip errors",
                                   xLabel: "time t (s)", yLabel: "desired − actual (mm)"});
  tipErrors.draw({xDomain, series: [
    {x: t, y: sim.tip.error_x.map((v) => v * 1000), colour: "#5e35b1", label: "x", legend: "x"},
    {x: t, y: sim.tip.error_y.map((v) => v * 1000), colour: "#e65100", label: "y", legend: "y"},
  ]});
  state.simPlots.push(tipErrors);
  const commands = new Plot(box, {id: "sim-valve-commands", title: "Valve commands",
                                  xLabel: "time t (s)", yLabel: "spool command (−1 … 1)"});
  commands.draw({xDomain, series: JOINTS.map((j) => ({
    x: t, y: sim.cylinders[j].command, colour: JOINT_COLOURS[j], label: j, legend: j}))});
  state.simPlots.push(commands);
  setTime(state.t);
}

// ---------------------------------------------------------------------------------------------
// Start-up

async function loadMachine() {
  const id = $("machine").value;
  if (!id) return;
  state.machine = await api("GET", `/machines/${encodeURIComponent(id)}`, undefined, "Machine");
  $("machine-name").textContent = state.machine.name;
}

async function loadCatalog() {
  // Machines and scenarios; again whenever the API key changes.
  showErrors([]);
  try {
    const machines = await api("GET", "/machines", undefined, "Loading machines");
    const select = $("machine");
    const previous = select.value;
    select.replaceChildren(...machines.map((m) => new Option(m.name, m.id)));
    if (machines.some((m) => m.id === previous)) select.value = previous;
    await loadMachine();
    const scenarios = await api("GET", "/scenarios", undefined, "Loading scenarios");
    state.scenarios = scenarios;
    const chosen = $("scenario").value;
    $("scenario").replaceChildren(...scenarios.map((s) => new Option(s.name, s.name)));
    if (scenarios.some((s) => s.name === chosen)) $("scenario").value = chosen;
    // The forms take the scenario's path on the first load only: a reload (a new API key)
    // keeps what the user typed.
    if (!state.catalogLoaded || $("scenario").value !== chosen) scenarioChanged();
    state.catalogLoaded = true;
    setStatus("Ready");
    $("plan-button").disabled = false;
  } catch (exc) {
    showErrors([exc]);
    setStatus(exc.status === 401 ? "The service needs an API key" : "");
  }
}

function init() {
  fillMethods();
  showSource();
  buildArmView();
  $("path-source").addEventListener("change", showSource);
  $("scenario").addEventListener("change", scenarioChanged);
  $("machine").addEventListener("change", () => loadMachine().catch((exc) => showErrors([exc])));
  $("api-key").addEventListener("change", loadCatalog);
  $("service-form").addEventListener("submit", (e) => { e.preventDefault(); loadCatalog(); });
  $("plan-button").addEventListener("click", planAll);
  $("simulate-button").addEventListener("click", simulate);
  $("play-button").addEventListener("click", () => (state.playing ? stop() : play()));
  $("time-slider").addEventListener("input", (e) => { stop(); setTime(Number(e.target.value)); });
  loadCatalog();
}

document.addEventListener("DOMContentLoaded", init);
