// besselnav explore: the page. Plain JavaScript and SVG, no library, nothing fetched but the
// server's own /api requests (the server's Content-Security-Policy says so too).
//
// The page holds the scene as a scenario file's tables (state.scene: robot, goal, controller,
// obstacles, simulation, ...), edits them in place, and posts them on every edit; the server
// reads them with the scenario file's reader and answers with the run, which is drawn as it
// comes. A newer edit aborts the older request (AbortController) and the server, told the
// edit's number, stops a run that a newer edit made moot.
"use strict";

const NS = "http://www.w3.org/2000/svg";
const COLOR = {
  path: "#1f5fa8", planA: "#1f5fa8", planB: "#e08a1e", region: "#d9534f", regionFill: "#f4c7c5",
  margin: "#f8dcdb", start: "#2c3e50", goal: "#1e7d32", switch: "#c0392b", via: "#7b3fa0",
  handle: "#ffffff", handleStroke: "#24303f", selected: "#ffb400", axis: "#777", grid: "#e6e6e6",
};
const HANDLE_PX = 6;       // handle radius, px
const ARROW_PX = 42;       // length of a pose's heading arrow, px
const BUSY_AFTER_MS = 250; // a request still running after this says so on the page

const state = {
  scene: null,        // the scenario file's tables
  view: null,         // {s: px per m, tx, ty: px}: X = s x + tx, Y = -s y + ty
  selected: null,     // index of the selected region
  edit: 0,            // number of the newest edit posted
  pending: null,      // {controller: AbortController, edit, started}
  answer: null,       // the newest run received
  error: null,        // the message of the newest refused edit
  drag: null,
  frame: 0,
  busyTimer: 0,
};

const $ = (id) => document.getElementById(id);
const world = () => $("world");

function el(name, attributes = {}, parent = null, text = null) {
  const node = document.createElementNS(NS, name);
  for (const [key, value] of Object.entries(attributes)) node.setAttribute(key, String(value));
  if (text !== null) node.textContent = text;
  if (parent) parent.appendChild(node);
  return node;
}

function fmt(value, digits = 4) {
  if (value === null || value === undefined) return "-";
  if (typeof value !== "number") return String(value);
  if (value === 0) return "0";
  const magnitude = Math.abs(value);
  return magnitude >= 1e5 || magnitude < 1e-3 ? value.toExponential(digits - 1) : value.toPrecision(digits);
}

// ---------------------------------------------------------------------------------------------
// The view: world metres to the SVG's pixels.

function size(svg) {
  const box = svg.getBoundingClientRect();
  return { w: Math.max(box.width, 100), h: Math.max(box.height, 100) };
}

function toPx(x, y) {
  const v = state.view;
  return [v.s * x + v.tx, -v.s * y + v.ty];
}

function toWorld(event) {
  const box = world().getBoundingClientRect();
  const v = state.view;
  return [(event.clientX - box.left - v.tx) / v.s, (v.ty - (event.clientY - box.top)) / v.s];
}

function sceneBounds() {
  const xs = [], ys = [];
  const add = (x, y, r = 0) => { xs.push(x - r, x + r); ys.push(y - r, y + r); };
  const scene = state.scene;
  add(scene.robot.x, scene.robot.y);
  add(scene.goal?.x ?? 0, scene.goal?.y ?? 0);
  for (const region of scene.obstacles || []) {
    if (region.shape === "circle") add(region.x, region.y, region.radius);
    else if (region.shape === "polygon") for (const [x, y] of region.vertices) add(x, y, region.margin || 0);
    else if (region.shape === "wall") add(region.point[0], region.point[1]);
  }
  const samples = state.answer?.samples;
  if (samples) for (let i = 0; i < samples.x.length; i += 1) add(samples.x[i], samples.y[i]);
  const finite = (values) => values.filter(Number.isFinite);
  return { xs: finite(xs), ys: finite(ys) };
}

function fitView() {
  const { xs, ys } = sceneBounds();
  const { w, h } = size(world());
  let [x0, x1, y0, y1] = [Math.min(...xs), Math.max(...xs), Math.min(...ys), Math.max(...ys)];
  const span = Math.max(x1 - x0, y1 - y0, 1e-6);
  x0 -= 0.08 * span; x1 += 0.08 * span; y0 -= 0.08 * span; y1 += 0.08 * span;
  const s = Math.min(w / (x1 - x0), h / (y1 - y0));
  state.view = { s, tx: w / 2 - s * (x0 + x1) / 2, ty: h / 2 + s * (y0 + y1) / 2 };
}

// ---------------------------------------------------------------------------------------------
// Drawing the plane.

function render() {
  const svg = world();
  const { w, h } = size(svg);
  svg.setAttribute("viewBox", `0 0 ${w} ${h}`);
  svg.setAttribute("width", w);
  svg.setAttribute("height", h);
  svg.replaceChildren();
  el("rect", { x: 0, y: 0, width: w, height: h, fill: "#ffffff", "data-drag": "pan" }, svg);
  const v = state.view;
  const layer = el("g", { id: "world-layer", transform: `matrix(${v.s} 0 0 ${-v.s} ${v.tx} ${v.ty})` }, svg);
  const px = 1 / v.s; // one pixel in metres
  drawRegions(layer, px, w, h);
  drawPath(layer, px);
  drawPose(layer, state.scene.robot, COLOR.start, "start", px);
  drawPose(layer, { x: 0, y: 0, theta: 0, ...state.scene.goal }, COLOR.goal, "goal", px);
  drawScale(svg, w, h);
  renderSummary();
  renderSeries();
}

function drawRegions(layer, px, w, h) {
  const far = 20 * Math.hypot(w, h) * px;
  (state.scene.obstacles || []).forEach((region, index) => {
    const chosen = index === state.selected;
    const outline = { stroke: chosen ? COLOR.selected : COLOR.region, "stroke-width": chosen ? 2.5 : 1.5,
      "vector-effect": "non-scaling-stroke" };
    const body = { "data-drag": "region", "data-index": index, class: "region", cursor: "move" };
    if (region.shape === "circle") {
      el("circle", { cx: region.x, cy: region.y, r: Math.max(region.radius, 0), fill: COLOR.regionFill,
        "fill-opacity": 0.8, ...outline, ...body, id: `region-${index}` }, layer);
      handle(layer, region.x + region.radius, region.y, px, "radius", index);
    } else if (region.shape === "polygon") {
      const points = region.vertices.map(([x, y]) => `${x},${y}`).join(" ");
      if (region.margin > 0) {
        el("polygon", { points, fill: COLOR.margin, stroke: COLOR.margin, "stroke-width": 2 * region.margin,
          "stroke-linejoin": "round", ...body }, layer);
      }
      el("polygon", { points, fill: COLOR.regionFill, "fill-opacity": 0.8, ...outline, ...body,
        id: `region-${index}` }, layer);
      region.vertices.forEach(([x, y], k) => handle(layer, x, y, px, "vertex", index, k));
    } else if (region.shape === "wall") {
      const [x, y] = region.point;
      const [nx, ny] = unit(region.normal);
      const m = region.margin || 0;
      const [bx, by] = [x + m * nx, y + m * ny];
      const [ux, uy] = [-ny, nx];
      const corners = [[bx + far * ux, by + far * uy], [bx - far * ux, by - far * uy],
        [bx - far * ux - far * nx, by - far * uy - far * ny], [bx + far * ux - far * nx, by + far * uy - far * ny]];
      el("polygon", { points: corners.map((c) => c.join(",")).join(" "), fill: COLOR.regionFill,
        "fill-opacity": 0.8, ...outline, ...body, id: `region-${index}` }, layer);
      if (m > 0) {
        el("line", { x1: x + far * ux, y1: y + far * uy, x2: x - far * ux, y2: y - far * uy,
          stroke: COLOR.region, "stroke-dasharray": "4 3", "stroke-width": 1, "vector-effect": "non-scaling-stroke" }, layer);
      }
      handle(layer, x, y, px, "wall-point", index);
      handle(layer, x + ARROW_PX * px * nx, y + ARROW_PX * px * ny, px, "wall-normal", index);
    }
  });
}

function unit([x, y]) {
  const length = Math.hypot(x, y);
  return length > 0 ? [x / length, y / length] : [0, 1];
}

function handle(layer, x, y, px, kind, index = -1, vertex = -1) {
  el("circle", { cx: x, cy: y, r: HANDLE_PX * px, fill: COLOR.handle, stroke: COLOR.handleStroke,
    "stroke-width": 1.2, "vector-effect": "non-scaling-stroke", class: "handle", cursor: "grab",
    "data-drag": kind, "data-index": index, "data-vertex": vertex }, layer);
}

function drawPose(layer, pose, color, name, px) {
  const length = ARROW_PX * px;
  const [x, y, theta] = [pose.x, pose.y, pose.theta];
  const [tx, ty] = [x + length * Math.cos(theta), y + length * Math.sin(theta)];
  const group = el("g", { id: name }, layer);
  el("line", { x1: x, y1: y, x2: tx, y2: ty, stroke: color, "stroke-width": 2.5, "vector-effect": "non-scaling-stroke" }, group);
  el("circle", { cx: x, cy: y, r: 7 * px, fill: color, stroke: "#fff", "stroke-width": 1.5,
    "vector-effect": "non-scaling-stroke", cursor: "move", "data-drag": `${name}-move` }, group);
  // The arrow's tip turns the pose.
  const back = 9 * px, wide = 5 * px, c = Math.cos(theta), s = Math.sin(theta);
  el("polygon", { points: [[tx, ty], [tx - back * c - wide * s, ty - back * s + wide * c],
    [tx - back * c + wide * s, ty - back * s - wide * c]].map((p) => p.join(",")).join(" "),
  fill: color, cursor: "grab", "data-drag": `${name}-turn`, class: "handle-tip" }, group);
  handle(group, tx, ty, px, `${name}-turn`);
  el("title", {}, group, `${name}: (${fmt(x)}, ${fmt(y)}) m, heading ${fmt(theta)} rad`);
}

function planOfPieces(planned) {
  // The plan each piece of the path belongs to: the last plan whose first piece is at or before it.
  const firsts = planned.segments.map((segment, k) => [segment.first_piece, k]).filter(([f]) => f !== null);
  firsts.sort((a, b) => a[0] - b[0]);
  return (piece) => {
    let plan = 0;
    for (const [first, k] of firsts) if (first <= piece) plan = k;
    return plan;
  };
}

function drawPath(layer, px) {
  const answer = state.answer;
  if (!answer) return;
  const group = el("g", { id: "run", class: state.error ? "stale" : "" }, layer);
  const { x, y, segment } = answer.samples;
  // The whole path as one polyline, its points the samples' doubles as they came.
  const points = x.map((xi, i) => `${xi},${y[i]}`).join(" ");
  el("polyline", { id: "path", points, fill: "none", stroke: COLOR.path, "stroke-width": 2,
    "stroke-linejoin": "round", "vector-effect": "non-scaling-stroke" }, group);
  if (answer.planned && answer.planned.segments.length) {
    // Each planned segment in its own colour, alternating, over the path.
    const plan = planOfPieces(answer.planned);
    let from = 0;
    for (let i = 1; i <= x.length; i += 1) {
      if (i === x.length || plan(segment[i]) !== plan(segment[from])) {
        const part = [];
        for (let j = from; j < Math.min(i + 1, x.length); j += 1) part.push(`${x[j]},${y[j]}`);
        el("polyline", { points: part.join(" "), fill: "none", class: "plan",
          stroke: plan(segment[from]) % 2 ? COLOR.planB : COLOR.planA, "stroke-width": 3,
          "vector-effect": "non-scaling-stroke" }, group);
        from = i;
      }
    }
    answer.planned.segments.forEach((planned, k) => {
      const [vx, vy, psi] = planned.via;
      const length = 0.6 * ARROW_PX * px;
      el("line", { x1: vx, y1: vy, x2: vx + length * Math.cos(psi), y2: vy + length * Math.sin(psi),
        stroke: COLOR.via, "stroke-width": 2, "vector-effect": "non-scaling-stroke" }, group);
      const mark = el("rect", { x: vx - 3.5 * px, y: vy - 3.5 * px, width: 7 * px, height: 7 * px,
        fill: COLOR.via, class: "via" }, group);
      el("title", {}, mark, `segment ${k + 1}: via (${fmt(vx)}, ${fmt(vy)}), heading ${fmt(psi)} rad, ` +
        `certified clearance ${fmt(planned.certified_clearance)} m`);
    });
  }
  answer.events.forEach((event, k) => {
    const mark = el("circle", { cx: event.x, cy: event.y, r: 5 * px, fill: COLOR.switch,
      stroke: "#fff", "stroke-width": 1, "vector-effect": "non-scaling-stroke", class: "switch",
      id: `switch-${k + 1}` }, group);
    el("title", {}, mark, `switch ${k + 1}: t = ${fmt(event.t)} s, heading ${fmt(event.theta)} rad, ` +
      `u1 ${fmt(event.u1_before)} -> ${fmt(event.u1_after)} m/s, obstacles[${event.obstacle}]`);
  });
}

function drawScale(svg, w, h) {
  // A scale bar of a round length, bottom left, in pixels (not flipped, so its label reads).
  const metres = 120 / state.view.s;
  const round = 10 ** Math.floor(Math.log10(metres));
  const length = [5, 2, 1].map((f) => f * round).find((l) => l <= metres) || round;
  const pixels = length * state.view.s;
  const g = el("g", { class: "scale" }, svg);
  el("line", { x1: 14, y1: h - 14, x2: 14 + pixels, y2: h - 14, stroke: "#333", "stroke-width": 2 }, g);
  el("text", { x: 14, y: h - 20, "font-size": 12, fill: "#333", "font-family": "sans-serif" }, g, `${fmt(length, 3)} m`);
}

// ---------------------------------------------------------------------------------------------
// The summary, the switches and the planned segments.

function renderSummary() {
  const message = $("message");
  message.hidden = !state.error;
  message.textContent = state.error || "";
  const answer = state.answer;
  $("scene-name").textContent = state.scene.name || "";
  document.body.dataset.state = state.pending || state.frame ? "busy" : state.error ? "error" : answer ? "idle" : "empty";
  if (!answer) return;
  const summary = answer.summary;
  const status = $("status");
  status.textContent = summary.status;
  status.className = summary.status === "converged" ? "converged" : "other";
  $("switches").textContent = String(summary.switches);
  $("final-distance").textContent = `${fmt(summary.final_distance)} m`;
  $("path-length").textContent = `${fmt(summary.path_length)} m`;
  $("min-clearance").textContent = summary.min_clearance === null ? "no regions" : `${fmt(summary.min_clearance)} m`;
  $("compute").textContent = `${fmt(answer.compute_ms, 3)} ms on the server, ${fmt(answer.round_trip_ms, 3)} ms round trip`;
  $("warnings").replaceChildren(...answer.warnings.map((text) => Object.assign(document.createElement("li"), { textContent: text })));
  $("events").replaceChildren(...(answer.events.length ? [] : [Object.assign(document.createElement("li"),
    { textContent: "none", className: "none" })]), ...answer.events.map((event) => Object.assign(document.createElement("li"), {
    textContent: `t ${fmt(event.t)} s, heading ${fmt(event.theta)} rad, at (${fmt(event.x)}, ${fmt(event.y)}), ` +
      `obstacles[${event.obstacle}], u1 ${fmt(event.u1_before)} -> ${fmt(event.u1_after)} m/s`,
  })));
  const planned = answer.planned;
  $("planned-details").hidden = !planned;
  const body = document.querySelector("#segments tbody");
  body.replaceChildren();
  if (planned) {
    planned.segments.forEach((segment, k) => {
      const row = body.insertRow();
      for (const text of [k + 1, `${fmt(segment.via[0])}, ${fmt(segment.via[1])}`, fmt(segment.via[2]),
        segment.certified_clearance === null ? "no region near" : `${fmt(segment.certified_clearance)} m`,
        `${fmt(segment.predicted_length)} m`]) row.insertCell().textContent = String(text);
    });
  }
}

// ---------------------------------------------------------------------------------------------
// The time series: u1, u2, theta and the clearance, against t, one band each.

function renderSeries() {
  const svg = $("series");
  const { w, h } = size(svg);
  svg.setAttribute("viewBox", `0 0 ${w} ${h}`);
  svg.setAttribute("width", w);
  svg.setAttribute("height", h);
  svg.replaceChildren();
  el("rect", { x: 0, y: 0, width: w, height: h, fill: "#ffffff" }, svg);
  const answer = state.answer;
  if (!answer) return;
  const { t } = answer.samples;
  const rows = [["u1", "m/s"], ["u2", "rad/s"], ["theta", "rad"], ["clearance", "m"]];
  const left = 100, right = 12, top = 8, bottom = 24, gap = 10;
  const band = (h - top - bottom - gap * (rows.length - 1)) / rows.length;
  // Before the panel is laid out it has no room: nothing to draw (the next render does).
  if (w - left - right <= 0 || band <= 0) return;
  const t0 = t[0], t1 = t[t.length - 1] > t0 ? t[t.length - 1] : t0 + 1;
  const X = (ti) => left + (w - left - right) * (ti - t0) / (t1 - t0);
  rows.forEach(([name, unitName], row) => {
    const values = answer.samples[name];
    const finite = values.filter((v) => v !== null && Number.isFinite(v));
    const y0 = top + row * (band + gap);
    const g = el("g", { class: "band", id: `series-${name}` }, svg);
    el("rect", { x: left, y: y0, width: w - left - right, height: band, fill: "none", stroke: COLOR.grid }, g);
    el("text", { x: 6, y: y0 + band / 2 + 4, "font-size": 12, fill: "#333", "font-family": "sans-serif" }, g,
      `${name} (${unitName})`);
    if (!finite.length) {
      el("text", { x: left + 8, y: y0 + band / 2 + 4, "font-size": 11, fill: COLOR.axis, "font-family": "sans-serif" },
        g, "no regions: no clearance");
      return;
    }
    let lo = Math.min(...finite), hi = Math.max(...finite);
    if (name === "clearance") lo = Math.min(lo, 0);
    if (hi === lo) { hi += 1e-9 + Math.abs(hi) * 0.1; lo -= 1e-9 + Math.abs(lo) * 0.1; }
    const Y = (v) => y0 + band - band * (v - lo) / (hi - lo);
    for (const [value, anchor] of [[hi, y0 + 10], [lo, y0 + band - 2]]) {
      el("text", { x: left - 4, y: anchor, "text-anchor": "end", "font-size": 10, fill: COLOR.axis,
        "font-family": "sans-serif" }, g, fmt(value, 3));
    }
    if (lo < 0 && hi > 0) {
      el("line", { x1: left, x2: w - right, y1: Y(0), y2: Y(0), stroke: COLOR.axis, "stroke-dasharray": "3 3" }, g);
    }
    for (const event of answer.events) {
      el("line", { x1: X(event.t), x2: X(event.t), y1: y0, y2: y0 + band, stroke: COLOR.switch,
        "stroke-opacity": 0.5 }, g);
    }
    // Broken where a value is missing (an infinite clearance).
    let part = [];
    const flush = () => {
      if (part.length > 1) el("polyline", { points: part.join(" "), fill: "none", stroke: COLOR.path, "stroke-width": 1.3 }, g);
      part = [];
    };
    values.forEach((v, i) => { if (v === null) flush(); else part.push(`${X(t[i]).toFixed(2)},${Y(v).toFixed(2)}`); });
    flush();
  });
  const axis = top + rows.length * band + (rows.length - 1) * gap;
  for (const [value, anchor] of [[t0, "start"], [t1, "end"]]) {
    el("text", { x: X(value), y: axis + 16, "text-anchor": anchor, "font-size": 11, fill: COLOR.axis,
      "font-family": "sans-serif" }, svg, `t = ${fmt(value)} s`);
  }
}

// ---------------------------------------------------------------------------------------------
// Talking to the server.

function scheduleCompute() {
  // One request per frame at most, however fast the pointer moves; the page is busy from now.
  document.body.dataset.state = "busy";
  if (!state.frame) state.frame = requestAnimationFrame(() => { state.frame = 0; compute(); });
}

async function compute() {
  state.edit += 1;
  const edit = state.edit;
  if (state.pending) state.pending.controller.abort();
  const controller = new AbortController();
  state.pending = { controller, edit, started: performance.now() };
  showBusy();
  let response, data;
  try {
    response = await fetch("api/simulate", {
      method: "POST", signal: controller.signal, body: JSON.stringify(state.scene),
      headers: { "Content-Type": "application/json", "X-Explore-Edit": String(edit) },
    });
    data = await response.json();
  } catch (error) {
    if (error.name === "AbortError") return; // a newer edit took over
    if (edit !== state.edit) return;
    state.error = `the server did not answer (${error.message}): is besselnav explore still running?`;
    finish();
    return;
  }
  if (edit !== state.edit || response.status === 409) return; // superseded
  if (response.ok) {
    data.round_trip_ms = performance.now() - state.pending.started;
    state.answer = data;
    state.error = null;
  } else {
    state.error = data.error || `HTTP ${response.status}`;
  }
  finish();
}

function finish() {
  state.pending = null;
  showBusy();
  render();
}

function showBusy() {
  clearInterval(state.busyTimer);
  const busy = $("busy");
  document.body.dataset.state = state.pending || state.frame ? "busy" : state.error ? "error" : state.answer ? "idle" : "empty";
  if (!state.pending) { busy.hidden = true; return; }
  const tell = () => {
    if (!state.pending) return;
    const seconds = (performance.now() - state.pending.started) / 1e3;
    if (seconds * 1e3 < BUSY_AFTER_MS) return;
    const mode = state.scene.controller?.avoidance === "planned"
      ? "the planned mode plans and certifies every segment" : `the ${state.scene.simulation?.engine || "analytic"} engine`;
    busy.textContent = `computing ${seconds.toFixed(1)} s (${mode}; a newer edit cancels this one)`;
    busy.hidden = false;
  };
  state.busyTimer = setInterval(tell, 100);
}

async function post(path, body, headers = {}) {
  const response = await fetch(path, { method: "POST", body, headers });
  if (!response.ok) {
    const data = await response.json().catch(() => ({}));
    throw new Error(data.error || `HTTP ${response.status}`);
  }
  return response;
}

async function saveScene() {
  try {
    const response = await post("api/save", JSON.stringify(state.scene), { "Content-Type": "application/json" });
    const match = /filename="([^"]+)"/.exec(response.headers.get("Content-Disposition") || "");
    download(await response.blob(), match ? match[1] : "scene.toml");
  } catch (error) {
    state.error = `not saved: ${error.message}`;
    render();
  }
}

async function loadScene(file) {
  document.body.dataset.state = "busy"; // until the loaded scene's run is drawn
  try {
    const response = await post("api/load", await file.text(), {
      "Content-Type": "application/toml", "X-Explore-Filename": encodeURIComponent(file.name),
    });
    state.scene = (await response.json()).scene;
    state.selected = null;
    state.answer = null;
    state.error = null;
    fillForm();
    fitView();
    render();
    await compute();
    fitView(); // the view holds the path too, now that it is known
    render();
  } catch (error) {
    state.error = error.message;
    render();
  }
}

// ---------------------------------------------------------------------------------------------
// Figures for download: the SVG as drawn, the round handles left out; a PNG drawn from it at twice the size.

function figure(svg) {
  const copy = svg.cloneNode(true);
  copy.querySelectorAll(".handle").forEach((node) => node.remove());
  copy.setAttribute("xmlns", NS);
  copy.removeAttribute("style");
  return new XMLSerializer().serializeToString(copy);
}

function downloadSvg(svg, name) {
  download(new Blob([figure(svg)], { type: "image/svg+xml" }), `${name}.svg`);
}

function downloadPng(svg, name) {
  const { w, h } = size(svg);
  const url = URL.createObjectURL(new Blob([figure(svg)], { type: "image/svg+xml" }));
  const image = new Image();
  image.onload = () => {
    const canvas = document.createElement("canvas");
    canvas.width = 2 * w; canvas.height = 2 * h;
    const context = canvas.getContext("2d");
    context.scale(2, 2);
    context.drawImage(image, 0, 0, w, h);
    URL.revokeObjectURL(url);
    canvas.toBlob((blob) => download(blob, `${name}.png`), "image/png");
  };
  image.src = url;
}

function download(blob, name) {
  const link = Object.assign(document.createElement("a"), { href: URL.createObjectURL(blob), download: name });
  document.body.appendChild(link);
  link.click();
  link.remove();
  setTimeout(() => URL.revokeObjectURL(link.href), 5000);
}

// ---------------------------------------------------------------------------------------------
// Editing: dragging in the plane, the form, adding and deleting regions.

function closestAngle(previous, angle) {
  // The heading is not wrapped (the controller needs the continuous angle): turn by the least.
  const turn = Math.atan2(Math.sin(angle - previous), Math.cos(angle - previous));
  return previous + turn;
}

function startDrag(event) {
  const target = event.target.closest("[data-drag]");
  if (!target || event.button !== 0) return;
  const kind = target.dataset.drag;
  const index = Number(target.dataset.index ?? -1);
  const vertex = Number(target.dataset.vertex ?? -1);
  if (index >= 0 && kind !== "pan") select(index);
  else if (kind === "pan") select(null);
  const region = index >= 0 ? state.scene.obstacles[index] : null;
  state.drag = { kind, index, vertex, from: toWorld(event), pixels: [event.clientX, event.clientY],
    original: JSON.parse(JSON.stringify(region ?? null)), view: { ...state.view } };
  world().setPointerCapture(event.pointerId);
  event.preventDefault();
}

function moveDrag(event) {
  const drag = state.drag;
  if (!drag) return;
  const [x, y] = toWorld(event);
  const [dx, dy] = [x - drag.from[0], y - drag.from[1]];
  const scene = state.scene;
  const region = drag.index >= 0 ? scene.obstacles[drag.index] : null;
  const original = drag.original;
  switch (drag.kind) {
    case "pan":
      state.view.tx = drag.view.tx + event.clientX - drag.pixels[0];
      state.view.ty = drag.view.ty + event.clientY - drag.pixels[1];
      render();
      return;
    case "start-move": Object.assign(scene.robot, { x, y }); break;
    case "goal-move": scene.goal = { ...scene.goal, x, y }; break;
    case "start-turn":
      scene.robot.theta = closestAngle(scene.robot.theta, Math.atan2(y - scene.robot.y, x - scene.robot.x));
      break;
    case "goal-turn": {
      const goal = { x: 0, y: 0, theta: 0, ...scene.goal };
      scene.goal = { ...scene.goal, theta: closestAngle(goal.theta, Math.atan2(y - goal.y, x - goal.x)) };
      break;
    }
    case "region":
      if (region.shape === "circle") Object.assign(region, { x: original.x + dx, y: original.y + dy });
      else if (region.shape === "polygon") region.vertices = original.vertices.map(([vx, vy]) => [vx + dx, vy + dy]);
      else region.point = [original.point[0] + dx, original.point[1] + dy];
      break;
    case "radius": region.radius = Math.hypot(x - region.x, y - region.y); break;
    case "vertex": region.vertices[drag.vertex] = [x, y]; break;
    case "wall-point": region.point = [x, y]; break;
    case "wall-normal": region.normal = unit([x - region.point[0], y - region.point[1]]); break;
    default: return;
  }
  edited();
}

function endDrag(event) {
  if (!state.drag) return;
  state.drag = null;
  if (world().hasPointerCapture(event.pointerId)) world().releasePointerCapture(event.pointerId);
}

function edited() {
  fillRegionForm();
  render();
  scheduleCompute();
}

function zoom(event) {
  event.preventDefault();
  const box = world().getBoundingClientRect();
  const [px, py] = [event.clientX - box.left, event.clientY - box.top];
  const [x, y] = toWorld(event);
  const factor = Math.exp(-event.deltaY * 0.0015);
  const v = state.view;
  v.s *= factor;
  v.tx = px - v.s * x;
  v.ty = py + v.s * y;
  render();
}

function select(index) {
  state.selected = index;
  $("delete-region").disabled = index === null;
  fillRegionForm();
}

function viewCentre() {
  const { w, h } = size(world());
  const v = state.view;
  return [(w / 2 - v.tx) / v.s, (v.ty - h / 2) / v.s, w / v.s, h / v.s];
}

function nice(value) {
  return Number(value.toPrecision(2));
}

function addRegion(shape) {
  const [cx, cy, width, height] = viewCentre();
  const r = nice(0.06 * Math.min(width, height));
  const regions = state.scene.obstacles = state.scene.obstacles || [];
  if (shape === "circle") regions.push({ shape, x: nice(cx), y: nice(cy), radius: r });
  else if (shape === "polygon") {
    regions.push({ shape, vertices: [[cx - r, cy - r], [cx + r, cy - r], [cx + r, cy + r], [cx - r, cy + r]]
      .map(([x, y]) => [nice(x), nice(y)]), margin: 0 });
  } else regions.push({ shape, point: [nice(cx), nice(cy - 0.4 * height)], normal: [0, 1], margin: 0 });
  select(regions.length - 1);
  edited();
}

function deleteRegion() {
  if (state.selected === null) return;
  state.scene.obstacles.splice(state.selected, 1);
  select(null);
  edited();
}

function readField(input) {
  // A field's text as the scenario file would hold it: a number where it reads as one, else the
  // text itself, which the server refuses with the scenario file's message; empty: the default.
  const text = input.value.trim();
  if (text === "") return undefined;
  if (input.dataset.kind === "integer" && /^[+-]?\d+$/.test(text)) return Number.parseInt(text, 10);
  const number = Number(text);
  if (input.dataset.kind !== "integer" && Number.isFinite(number)) return number;
  return input.tagName === "SELECT" ? input.value : text;
}

function sceneTable(path, create) {
  // The scene's table at a dotted path ("robot.limits"), made if `create`; null if absent.
  let table = state.scene;
  for (const key of path.split(".")) {
    if (table[key] === undefined) {
      if (!create) return null;
      table[key] = {};
    }
    table = table[key];
  }
  return table;
}

function fillForm() {
  for (const input of $("controller").querySelectorAll("[data-table]")) {
    const table = sceneTable(input.dataset.table, false) || {};
    const fallback = { basis: "bessel", avoidance: "paper", engine: "analytic", timing: "exponential" }[input.name];
    const value = table[input.name] ?? fallback ?? "";
    input.value = String(value);
  }
}

function fieldChanged(event) {
  const input = event.target;
  if (!input.dataset.table && !input.dataset.key) return;
  if (input.dataset.key !== undefined) {
    const region = state.scene.obstacles[state.selected];
    const value = readField(input);
    if (value === undefined) delete region[input.dataset.key]; else region[input.dataset.key] = value;
  } else {
    const table = sceneTable(input.dataset.table, true);
    const value = input.tagName === "SELECT" ? input.value : readField(input);
    if (value === undefined) delete table[input.name]; else table[input.name] = value;
    const [parent, child] = input.dataset.table.split(".");
    // A sub-table emptied ([robot.limits] without a limit) goes, as a file would leave it out.
    if (child !== undefined && Object.keys(table).length === 0) delete state.scene[parent][child];
  }
  render();
  scheduleCompute();
}

function fillRegionForm() {
  const fields = $("region-fields");
  const region = state.selected === null ? null : state.scene.obstacles[state.selected];
  fields.hidden = !region;
  if (!region) return;
  $("region-legend").textContent = `obstacles[${state.selected}]: ${region.shape}`;
  const keys = { circle: ["x", "y", "radius"], polygon: ["margin"], wall: ["margin"] }[region.shape] || [];
  const inputs = $("region-inputs");
  if (inputs.dataset.for !== `${state.selected}:${region.shape}`) {
    inputs.dataset.for = `${state.selected}:${region.shape}`;
    inputs.replaceChildren(...keys.map((key) => {
      const label = document.createElement("label");
      label.textContent = `${key} (m) `;
      const input = Object.assign(document.createElement("input"), { type: "text", inputMode: "decimal" });
      input.dataset.key = key;
      label.appendChild(input);
      return label;
    }));
  }
  for (const input of inputs.querySelectorAll("input")) {
    if (document.activeElement !== input) input.value = String(region[input.dataset.key] ?? 0);
  }
}

// ---------------------------------------------------------------------------------------------

async function start() {
  const response = await fetch("api/initial");
  const data = await response.json();
  state.scene = data.scene;
  state.edit = data.next_edit; // edit numbers go on from the server's newest (a reloaded page)
  fillForm();
  fitView();
  render();
  const svg = world();
  svg.addEventListener("pointerdown", startDrag);
  svg.addEventListener("pointermove", moveDrag);
  svg.addEventListener("pointerup", endDrag);
  svg.addEventListener("pointercancel", endDrag);
  svg.addEventListener("wheel", zoom, { passive: false });
  $("controller").addEventListener("input", fieldChanged);
  $("controller").addEventListener("change", fieldChanged);
  $("controller").addEventListener("submit", (event) => event.preventDefault());
  $("add-circle").onclick = () => addRegion("circle");
  $("add-polygon").onclick = () => addRegion("polygon");
  $("add-wall").onclick = () => addRegion("wall");
  $("delete-region").onclick = deleteRegion;
  $("fit-view").onclick = () => { fitView(); render(); };
  $("save-scene").onclick = saveScene;
  $("load-file").onchange = (event) => {
    const [file] = event.target.files;
    event.target.value = "";
    if (file) loadScene(file);
  };
  const name = () => state.scene.name || "scene";
  $("world-svg").onclick = () => downloadSvg(world(), `${name()}-plane`);
  $("world-png").onclick = () => downloadPng(world(), `${name()}-plane`);
  $("series-svg").onclick = () => downloadSvg($("series"), `${name()}-series`);
  $("series-png").onclick = () => downloadPng($("series"), `${name()}-series`);
  document.addEventListener("keydown", (event) => {
    const typing = ["INPUT", "SELECT", "TEXTAREA"].includes(document.activeElement?.tagName);
    if (!typing && (event.key === "Delete" || event.key === "Backspace")) deleteRegion();
  });
  window.addEventListener("resize", () => render());
  await compute();
  // After the first run the view includes the path.
  fitView();
  render();
}

window.explore = { state, compute, fitView, render };
start();
