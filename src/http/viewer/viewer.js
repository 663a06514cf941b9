// splinetrack viewer: a map, its cells, a certified route and simulated agents, all drawn from the
// service's own answers. Plain ES module, no dependencies, no build step; every number shown is
// one the API answered (formatted by `fmt`).

const $ = (id) => document.getElementById(id);
const SVG = 'http://www.w3.org/2000/svg';

const state = {
  kind: null, // 'map' | 'scenario'
  example: '', // the example's name, if one was loaded
  map: null, // the map document (boundary/holes or GeoJSON), as sent
  base: {}, // a loaded plan request's other members (parameters, dynamics), kept as sent
  scenario: null, // a loaded scenario document
  start: null,
  goal: null,
  plan: null, // the /v1/plan answer
  solved: null, // the scenario report (plan.result or /v1/scenarios answer)
  shown: null, // the scenario document drawn (plan.scenario or the loaded one)
  decomposition: null,
  rollout: null,
  selectedCell: null,
  selectedAgent: 0,
  time: 0,
  end: 0,
  playing: false,
  lastFrame: 0,
  frames: 0,
  sent: null, // { doc } last document sent
  fleetRobots: [], // the fleet's robots as entered: {id, start, goal, …any other member loaded}
  pendingStart: null, // a robot's start clicked, its goal not yet
  fleet: null, // the /v1/fleet/plan answer
  fleetRollout: null, // the /v1/fleet/rollouts answer for it
  fleetPositions: [], // each answered robot's reference point at the current time
};
window.splinetrackViewer = state; // for tests and the curious

// ------------------------------------------------------------------------------------------------
// Numbers and the API
// ------------------------------------------------------------------------------------------------

/** The form in which the viewer shows a number: 6 significant digits. */
export function fmt(v) {
  if (v === null || v === undefined) return '–';
  if (typeof v !== 'number') return String(v);
  if (v === 0) return '0';
  return Number(v.toPrecision(6)).toString();
}

function status(text) {
  $('status').textContent = text;
}

async function api(method, path, body) {
  const init = { method, headers: {} };
  if (body !== undefined) {
    init.headers['content-type'] = 'application/json';
    init.body = JSON.stringify(body);
  }
  let r;
  let text;
  try {
    r = await fetch(path, init);
    text = await r.text();
  } catch (e) {
    // no answer at all (the service is down, the connection dropped): shown as a refusal is
    return { ok: false, status: 0, json: { code: 'no_answer', detail: `The service did not answer ${method} ${path}: ${e.message}` } };
  }
  let json = null;
  try {
    json = JSON.parse(text);
  } catch (_) {
    json = { detail: text };
  }
  return { ok: r.ok, status: r.status, json };
}

// ------------------------------------------------------------------------------------------------
// Geometry
// ------------------------------------------------------------------------------------------------

/** The polygons of a map document, each `{outer, holes}`: from `{boundary, holes}`, or a GeoJSON
 * Polygon or MultiPolygon (bare or as a Feature's geometry). */
function mapPolygons(map) {
  if (!map) return [];
  if (Array.isArray(map.boundary)) return [{ outer: map.boundary, holes: map.holes || [] }];
  const g = map.type === 'Feature' ? map.geometry || {} : map;
  const polygons = g.type === 'Polygon' ? [g.coordinates] : g.type === 'MultiPolygon' ? g.coordinates : [];
  const open = (r) => (r.length > 1 && r[0][0] === r[r.length - 1][0] && r[0][1] === r[r.length - 1][1] ? r.slice(0, -1) : r);
  return (polygons || [])
    .filter((rings) => Array.isArray(rings) && rings.length > 0 && Array.isArray(rings[0]))
    .map((rings) => ({ outer: open(rings[0]), holes: rings.slice(1).map(open) }));
}

/** An occupancy grid's picture, as an image URL with its size in pixels (PGM P5/P2 drawn on a
 * canvas; PNG as it is), or null. */
async function gridPicture(grid) {
  let bytes;
  try {
    bytes = Uint8Array.from(atob(grid.image.replace(/\s/g, '')), (c) => c.charCodeAt(0));
  } catch (_) {
    return null;
  }
  if (bytes[0] === 0x89 && bytes[1] === 0x50) {
    const url = `data:image/png;base64,${grid.image.replace(/\s/g, '')}`;
    const img = new Image();
    img.src = url;
    try {
      await img.decode();
    } catch (_) {
      return null;
    }
    return { url, width: img.naturalWidth, height: img.naturalHeight };
  }
  if (bytes[0] !== 0x50 || (bytes[1] !== 0x35 && bytes[1] !== 0x32)) return null;
  // the header: magic, width, height, maxval, with # comments; P5 then one byte (or two) a pixel
  const ascii = bytes[1] === 0x32;
  let at = 2;
  const token = () => {
    for (;;) {
      while (at < bytes.length && /\s/.test(String.fromCharCode(bytes[at]))) at++;
      if (bytes[at] !== 0x23) break;
      while (at < bytes.length && bytes[at] !== 0x0a) at++;
    }
    let t = '';
    while (at < bytes.length && !/\s/.test(String.fromCharCode(bytes[at]))) t += String.fromCharCode(bytes[at++]);
    return Number(t);
  };
  const width = token();
  const height = token();
  const maxval = token();
  if (!(width > 0 && height > 0 && maxval > 0) || width * height > 4e7) return null;
  at++;
  const canvas = document.createElement('canvas');
  canvas.width = width;
  canvas.height = height;
  const g = canvas.getContext('2d');
  const data = g.createImageData(width, height);
  const wide = maxval > 255;
  for (let i = 0; i < width * height; i++) {
    let v;
    if (ascii) v = token();
    else if (wide) v = (bytes[at + 2 * i] << 8) | bytes[at + 2 * i + 1];
    else v = bytes[at + i];
    const grey = Math.round((255 * (v || 0)) / maxval);
    data.data.set([grey, grey, grey, 255], 4 * i);
  }
  g.putImageData(data, 0, 0);
  return { url: canvas.toDataURL('image/png'), width, height };
}

/** The corners of an occupancy grid in map coordinates. */
function gridCorners(grid, picture) {
  const [ox, oy, yaw] = grid.origin;
  const w = picture.width * grid.resolution;
  const h = picture.height * grid.resolution;
  const c = Math.cos(yaw || 0);
  const s = Math.sin(yaw || 0);
  return [[0, 0], [w, 0], [w, h], [0, h]].map(([x, y]) => [ox + c * x - s * y, oy + s * x + c * y]);
}

/** A 2-D cell's polygon: its vertices, or its half-spaces `n·x ≤ g` clipped from a large box. */
function cellPolygon(cell) {
  if (Array.isArray(cell.vertices)) return cell.vertices;
  const h = cell.halfspaces || cell;
  const normals = h.normals || h.a;
  const offsets = h.offsets || h.b;
  if (!normals || !offsets) return [];
  const big = 1e6;
  let poly = [[-big, -big], [big, -big], [big, big], [-big, big]];
  normals.forEach((n, i) => {
    const g = offsets[i];
    const side = (p) => n[0] * p[0] + n[1] * p[1] - g;
    const out = [];
    poly.forEach((p, k) => {
      const q = poly[(k + 1) % poly.length];
      const sp = side(p);
      const sq = side(q);
      if (sp <= 0) out.push(p);
      if ((sp < 0 && sq > 0) || (sp > 0 && sq < 0)) {
        const t = sp / (sp - sq);
        out.push([p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])]);
      }
    });
    poly = out;
  });
  return poly;
}

/** The point of a Bézier curve at s ∈ [0, 1] (de Casteljau). */
function bezier(points, s) {
  let p = points.map((q) => q.slice());
  for (let r = p.length - 1; r > 0; r--) {
    for (let i = 0; i < r; i++) {
      p[i] = [p[i][0] + s * (p[i + 1][0] - p[i][0]), p[i][1] + s * (p[i + 1][1] - p[i][1])];
    }
  }
  return p[0];
}

function bounds(points) {
  const b = { x0: Infinity, y0: Infinity, x1: -Infinity, y1: -Infinity };
  for (const p of points) {
    b.x0 = Math.min(b.x0, p[0]);
    b.y0 = Math.min(b.y0, p[1]);
    b.x1 = Math.max(b.x1, p[0]);
    b.y1 = Math.max(b.y1, p[1]);
  }
  return b;
}

/** γ as a colour, from light (the smallest γ of the route) to dark blue (the largest). */
export function gammaColour(gamma, lo, hi) {
  // rates within 10⁻⁶ of each other are one rate (a solver's last digits are not a difference)
  const t = hi - lo > 1e-6 * Math.abs(hi) ? (gamma - lo) / (hi - lo) : 1;
  const stops = [[253, 231, 37], [94, 201, 98], [33, 145, 140], [59, 82, 139]];
  const x = Math.min(Math.max(t, 0), 1) * (stops.length - 1);
  const i = Math.min(Math.floor(x), stops.length - 2);
  const f = x - i;
  const c = stops[i].map((v, k) => Math.round(v + f * (stops[i + 1][k] - v)));
  return `rgb(${c[0]},${c[1]},${c[2]})`;
}

// ------------------------------------------------------------------------------------------------
// Drawing
// ------------------------------------------------------------------------------------------------

function el(name, attrs = {}, parent = null) {
  const e = document.createElementNS(SVG, name);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (parent) parent.appendChild(e);
  return e;
}

const points = (ring) => ring.map((p) => `${p[0]},${p[1]}`).join(' ');

let world = null; // the <g> in map coordinates (y up)

function draw() {
  const svg = $('view');
  svg.replaceChildren();
  const polygons = mapPolygons(state.map);
  const grid = state.map && state.map.occupancy_grid;
  const cells = state.shown ? state.shown.cells.map(cellPolygon) : [];
  const all = [];
  polygons.forEach((p) => all.push(...p.outer));
  if (grid && state.gridPicture) all.push(...gridCorners(grid, state.gridPicture));
  for (const r of state.fleetRobots) for (const p of [r.start, r.goal]) if (isPoint(p)) all.push(p);
  cells.forEach((c) => all.push(...c));
  if (state.start) all.push(state.start);
  if (state.goal) all.push(state.goal);
  if (all.length === 0) {
    world = null;
    return;
  }
  const b = bounds(all);
  const pad = 0.03 * Math.max(b.x1 - b.x0, b.y1 - b.y0, 1e-3);
  svg.setAttribute('viewBox', `${b.x0 - pad} ${-b.y1 - pad} ${b.x1 - b.x0 + 2 * pad} ${b.y1 - b.y0 + 2 * pad}`);
  svg.setAttribute('preserveAspectRatio', 'xMidYMid meet');
  world = el('g', { transform: 'scale(1,-1)', id: 'world' }, svg);
  state.unit = Math.max(b.x1 - b.x0, b.y1 - b.y0) / 400; // about one pixel's worth, for markers
  if (polygons.length) {
    el('rect', { class: 'obstacle', x: b.x0 - pad, y: b.y0 - pad, width: b.x1 - b.x0 + 2 * pad, height: b.y1 - b.y0 + 2 * pad }, world);
    for (const p of polygons) {
      el('polygon', { class: 'free', points: points(p.outer) }, world);
      p.holes.forEach((h) => el('polygon', { class: 'obstacle', points: points(h) }, world));
    }
  }
  if (grid && state.gridPicture) {
    // the picture's bottom-left corner at the origin, turned by yaw; its top row is the far edge
    const p = state.gridPicture;
    const [ox, oy, yaw] = grid.origin;
    const h = p.height * grid.resolution;
    const g = el('g', { transform: `translate(${ox},${oy}) rotate(${((yaw || 0) * 180) / Math.PI}) translate(0,${h}) scale(1,-1)` }, world);
    el('image', { href: p.url, x: 0, y: 0, width: p.width * grid.resolution, height: h, preserveAspectRatio: 'none', class: 'grid', id: 'grid' }, g);
  }
  const decomposed = el('g', { id: 'cells' }, world);
  // the mesh can be hidden: on a dense decomposition it covers the map
  if (!$('show-cells').checked) decomposed.setAttribute('display', 'none');
  if (state.decomposition) {
    state.decomposition.cells.forEach((c) => el('polygon', { class: 'cell', points: points(cellPolygon(c)) }, decomposed));
  }
  drawRoute(cells);
  drawMarkers();
  drawFleet();
  drawAgents();
}

function drawRoute(cells) {
  if (!state.shown) return;
  const g = el('g', { id: 'route' }, world);
  const report = state.solved ? state.solved.cells : [];
  const gammas = report.filter((c) => c.status === 'certified').map((c) => c.gamma);
  const lo = Math.min(...gammas);
  const hi = Math.max(...gammas);
  cells.forEach((poly, i) => {
    const r = report[i];
    const certified = r && r.status === 'certified';
    const p = el('polygon', {
      class: `route-cell${certified ? '' : ' refused'}`,
      points: points(poly),
      tabindex: '0',
      'data-cell': String(i),
      role: 'button',
      'aria-label': `cell ${i}: ${r ? r.status : 'not solved'}${certified ? `, γ = ${fmt(r.gamma)}` : ''}`,
    }, g);
    if (certified) p.style.fill = gammaColour(r.gamma, lo, hi);
    // hover or focus shows the cell; a click goes through to the map (it places the start or goal)
    const select = () => showCell(i);
    p.addEventListener('mouseenter', select);
    p.addEventListener('focus', select);
  });
  // the reference and its tube
  const d = referencePath(state.shown.segments);
  const params = state.shown.parameters || {};
  if (params.certificate === 'tube' && params.tube_radius > 0) {
    el('path', { class: 'tube', d, 'stroke-width': 2 * params.tube_radius, id: 'tube' }, g);
  }
  el('path', { class: 'reference', d, id: 'reference' }, g);
}

/** An SVG path along the segments' Bézier curves (41 points a segment). */
function referencePath(segments) {
  return segments
    .map((s, k) => {
      const pts = [];
      for (let j = 0; j <= 40; j++) pts.push(bezier(s.control_points, j / 40));
      return (k === 0 ? 'M' : 'L') + pts.map((q) => `${q[0]},${q[1]}`).join(' L');
    })
    .join(' ');
}

function drawMarkers() {
  const g = el('g', { id: 'markers' }, world);
  const r = 4 * state.unit;
  if (state.start) el('circle', { class: 'marker-start', cx: state.start[0], cy: state.start[1], r, id: 'start-marker' }, g);
  if (state.goal) el('circle', { class: 'marker-goal', cx: state.goal[0], cy: state.goal[1], r, id: 'goal-marker' }, g);
}

// Agents are drawn on two canvases over the map: their trails once, their dots every frame (100
// moving SVG circles would make the browser repaint the whole map each frame).

const AGENT = '#2e7d32';
const COLLIDED = '#b3261e';
const SATURATED = '#f0a500';

/** Sizes a canvas to its box in device pixels; its 2-D context, in map coordinates. */
function mapContext(canvas) {
  const ratio = window.devicePixelRatio || 1;
  const box = canvas.getBoundingClientRect();
  canvas.width = Math.max(1, Math.round(box.width * ratio));
  canvas.height = Math.max(1, Math.round(box.height * ratio));
  const g = canvas.getContext('2d');
  g.setTransform(1, 0, 0, 1, 0, 0);
  g.clearRect(0, 0, canvas.width, canvas.height);
  if (!world) return null;
  const m = world.getScreenCTM();
  g.setTransform(m.a * ratio, m.b * ratio, m.c * ratio, m.d * ratio, (m.e - box.left) * ratio, (m.f - box.top) * ratio);
  return { g, pixel: 1 / (Math.hypot(m.a, m.b) * ratio) };
}

function drawAgents() {
  const trails = mapContext($('trails'));
  state.layer = mapContext($('agents-layer'));
  state.positions = [];
  if (!state.rollout || !trails) return;
  const { g, pixel } = trails;
  g.lineWidth = pixel;
  g.strokeStyle = 'rgba(90, 100, 120, 0.25)';
  for (const a of state.rollout.agents) {
    if (a.path.length === 0) continue;
    g.beginPath();
    a.path.forEach((p, k) => (k ? g.lineTo(p[1], p[2]) : g.moveTo(p[1], p[2])));
    g.stroke();
    // a collision from the first sample outside the cell on; if it fell between samples, from the
    // sample of least clearance
    const m = a.monitor || [];
    let k = m.findIndex((row) => row[1] < 0);
    if (k < 0 && m.length) k = m.reduce((best, row, j) => (row[1] < m[best][1] ? j : best), 0);
    a.collidedAt = a.collided ? (k >= 0 ? a.path[k][0] : 0) : Infinity;
  }
  placeAgents();
}

/** The sample index at or before `t` (binary search over the path's times). */
function sampleAt(path, t) {
  let lo = 0;
  let hi = path.length - 1;
  if (t >= path[hi][0]) return hi;
  while (hi - lo > 1) {
    const mid = (lo + hi) >> 1;
    if (path[mid][0] <= t) lo = mid;
    else hi = mid;
  }
  return lo;
}

/** Where a sampled path `[t, x, y, …]` is at time `t`: linear between samples, its last after. */
function pathAt(p, t) {
  const k = sampleAt(p, t);
  const q = p[Math.min(k + 1, p.length - 1)];
  const span = q[0] - p[k][0];
  const f = span > 0 ? Math.min(Math.max((t - p[k][0]) / span, 0), 1) : 0;
  return [p[k][1] + f * (q[1] - p[k][1]), p[k][2] + f * (q[2] - p[k][2])];
}

/** Moves every agent to where its path is at the current time (linear between samples). */
function placeAgents() {
  const t = state.time;
  const layer = state.layer;
  if (state.rollout && layer) {
    const { g, pixel } = layer;
    g.save();
    g.setTransform(1, 0, 0, 1, 0, 0);
    g.clearRect(0, 0, g.canvas.width, g.canvas.height);
    g.restore();
    const r = 4 * pixel;
    state.rollout.agents.forEach((a, i) => {
      if (a.path.length === 0) return;
      const [x, y] = pathAt(a.path, t);
      state.positions[i] = [x, y];
      g.fillStyle = t >= a.collidedAt ? COLLIDED : (a.saturated_steps || 0) > 0 ? SATURATED : AGENT;
      g.beginPath();
      g.arc(x, y, i === state.selectedAgent ? 1.6 * r : r, 0, 2 * Math.PI);
      g.fill();
    });
  }
  placeFleet();
  $('time').value = String(t);
  $('time-value').textContent = `${t.toFixed(2)} s`;
  drawCursor();
}

// ------------------------------------------------------------------------------------------------
// Panels
// ------------------------------------------------------------------------------------------------

function summaryRow(dl, term, value, key) {
  const dt = document.createElement('dt');
  dt.textContent = term;
  const dd = document.createElement('dd');
  dd.textContent = value;
  if (key) dd.dataset.key = key;
  dl.append(dt, dd);
}

function showSummary() {
  const dl = $('summary');
  dl.replaceChildren();
  if (state.fleet) {
    showFleetSummary(dl);
    return;
  }
  if (!state.solved) return;
  const s = state.solved;
  summaryRow(dl, 'status', s.status, 'status');
  // a unicycle's rollout: what "certified" speaks of differs from a point robot's
  const note = state.rollout && lookaheadNote(state.rolloutModel, (state.shown.parameters || {}).clearance, state.rollout.agents.some((a) => a.saturated_steps > 0));
  if (note) noteRow(dl, note);
  summaryRow(dl, 'id', s.id.slice(0, 12) + '…', 'id');
  summaryRow(dl, 'cells', String(s.cells.length), 'cells');
  const duration = state.shown.segments.reduce((t, seg) => t + seg.duration, 0);
  summaryRow(dl, 'duration (s), Σ of segments', fmt(duration), 'duration');
  const gammas = s.cells.filter((c) => c.status === 'certified').map((c) => c.gamma);
  if (gammas.length) {
    summaryRow(dl, 'least gamma γ (1/s)', fmt(Math.min(...gammas)), 'min-gamma');
    summaryRow(dl, 'largest gamma γ (1/s)', fmt(Math.max(...gammas)), 'max-gamma');
  }
  if (state.plan) {
    summaryRow(dl, 'route (map cells)', state.plan.route.join(' → '), 'route');
    summaryRow(dl, 'adjustments', String(state.plan.adjustments.length), 'adjustments');
  }
  if (state.rollout) {
    const r = state.rollout.summary;
    summaryRow(dl, 'agents', String(r.agents), 'agents');
    summaryRow(dl, 'arrived', String(r.arrived), 'arrived');
    summaryRow(dl, 'collisions', String(r.collisions), 'collisions');
    summaryRow(dl, 'min_clearance (m)', fmt(r.min_clearance), 'min-clearance');
    summaryRow(dl, 'max_error (m)', fmt(r.max_error), 'max-error');
    // a tube certificate's counts: the agents that started inside the tube and stayed in it
    if (r.started_in_tube !== undefined && r.started_in_tube !== null) summaryRow(dl, 'started_in_tube', String(r.started_in_tube), 'started-in-tube');
    if (r.tube_held !== undefined && r.tube_held !== null) summaryRow(dl, 'tube_held', String(r.tube_held), 'tube-held');
    // with wheel limits the answer counts each agent's saturated steps (absent without limits)
    if (state.rollout.agents.some((a) => a.saturated_steps !== undefined && a.saturated_steps !== null)) {
      const saturated = state.rollout.agents.filter((a) => (a.saturated_steps || 0) > 0).length;
      summaryRow(dl, 'agents with saturated_steps (orange)', String(saturated), 'saturated');
    }
  }
}

// The look-ahead note under "certified": what the certificate covers for a unicycle.
function noteRow(dl, note) {
  const dd = document.createElement('dd');
  dd.className = 'note';
  dd.id = 'lookahead-note';
  dd.textContent = note;
  dl.appendChild(dd);
}

function showFleetSummary(dl) {
  const f = state.fleet;
  summaryRow(dl, 'robots', String(f.robots.length), 'fleet-robots');
  summaryRow(dl, 'order', f.order.join(', '), 'order');
  summaryRow(dl, 'replans', String(f.replans), 'replans');
  summaryRow(dl, 'quality.makespan (s)', fmt(f.quality.makespan), 'makespan');
  summaryRow(dl, 'quality.sum_of_costs (s)', fmt(f.quality.sum_of_costs), 'sum-of-costs');
  if (f.separation) {
    summaryRow(dl, 'separation.min_margin (m)', `${fmt(f.separation.min_margin)} (${f.separation.pair.join(', ')} at t = ${fmt(f.separation.t)} s)`, 'min-margin');
    summaryRow(dl, 'separation.lower_bound (m)', fmt(f.separation.lower_bound), 'lower-bound');
  }
  const sim = state.fleetRollout;
  if (sim) {
    const note = lookaheadNote(state.rolloutModel, Math.min(...f.robots.map((r) => (r.plan.scenario.parameters || {}).clearance || 0)), sim.robots.some((r) => r.saturated_steps > 0));
    if (note) noteRow(dl, note);
    summaryRow(dl, 'arrived', String(sim.summary.arrived), 'arrived');
    summaryRow(dl, 'wall_collisions', String(sim.summary.wall_collisions), 'wall-collisions');
    summaryRow(dl, 'robot_contacts', String(sim.summary.robot_contacts), 'robot-contacts');
    summaryRow(dl, 'min_distance (m)', fmt(sim.summary.min_distance), 'min-distance');
  }
  f.robots.forEach((r, i) => {
    const holds = r.schedule.holds.length;
    const delay = r.schedule.start_delay > 0 ? `, waits ${fmt(r.schedule.start_delay)} s` : '';
    summaryRow(dl, r.id, `${r.plan.result.status}; arrival ${fmt(r.arrival)} s, delay ${fmt(r.delay)} s, ${holds} hold${holds === 1 ? '' : 's'}${delay}`, `robot-${i}`);
    dl.lastChild.previousSibling.style.color = robotColour(i);
  });
}

function showCell(i) {
  document.querySelectorAll('.route-cell').forEach((p) => p.classList.toggle('selected', p.dataset.cell === String(i)));
  const box = $('cell-info');
  box.replaceChildren();
  const r = state.solved && state.solved.cells[i];
  if (!r) return;
  const table = document.createElement('table');
  const row = (k, v) => {
    const tr = table.insertRow();
    const th = document.createElement('th');
    th.textContent = k;
    tr.appendChild(th);
    tr.insertCell().textContent = v;
  };
  row('cell', String(i));
  row('status', r.status);
  row('gamma γ (1/s)', fmt(r.gamma));
  row('binding', (r.binding || []).join(', ') || 'none');
  if (r.check) row('check.max_violation', fmt(r.check.max_violation));
  if (r.diagnosis) row('diagnosis', typeof r.diagnosis === 'string' ? r.diagnosis : JSON.stringify(r.diagnosis));
  if (state.plan) {
    const adj = state.plan.adjustments.filter((a) => a.cell === i);
    row('adjustments', adj.length ? adj.map((a) => `${a.kind}: ${a.detail}`).join('; ') : 'none');
  }
  box.appendChild(table);
  box.dataset.cell = String(i);
}

/** Forgets every answer (decomposition, plan, solve, rollout, fleet) and empties the panels that
 * showed them: what stays drawn is what was sent (the map, the start, the goal, the robots). */
function clearAnswers() {
  setPlaying(false);
  state.plan = null;
  state.solved = null;
  state.shown = null;
  state.decomposition = null;
  state.rollout = null;
  state.rolloutModel = null;
  state.fleet = null;
  state.fleetRollout = null;
  state.selectedCell = null;
  state.time = 0;
  state.end = 0;
  $('time').max = '0';
  $('plots').replaceChildren();
  $('cell-info').replaceChildren();
  $('summary').replaceChildren();
}

/** A refused request: no answer of before stays in the picture or the panels (it would read as
 * the answer to this request); the problem is shown, its `detail` and each of its `errors` with
 * its pointer, and the pointers are marked in the document sent. */
function showError(res, doc) {
  clearAnswers();
  draw();
  const box = $('error');
  box.hidden = false;
  box.replaceChildren();
  const p = document.createElement('p');
  p.textContent = `${res.status} ${res.json.code || ''}: ${res.json.detail || res.json.title || ''}`;
  box.appendChild(p);
  const items = res.json.errors || [];
  if (items.length) {
    const ul = document.createElement('ul');
    for (const e of items) {
      const li = document.createElement('li');
      li.textContent = `${e.pointer || '(whole document)'}: ${e.code} — ${e.message}`;
      ul.appendChild(li);
    }
    box.appendChild(ul);
  }
  echo(doc, items.map((e) => e.pointer).filter((x) => typeof x === 'string'));
  status(`The service refused the request (${res.status}${res.json.code ? ` ${res.json.code}` : ''}).`);
}

function clearError() {
  $('error').hidden = true;
  $('error').replaceChildren();
}

/** Pretty JSON of `doc` and where each JSON pointer's value lies in it. */
export function locate(doc) {
  const where = new Map();
  let out = '';
  const esc = (s) => s.replace(/~/g, '~0').replace(/\//g, '~1');
  const walk = (v, ptr, indent) => {
    const start = out.length;
    if (Array.isArray(v)) {
      if (v.length === 0) out += '[]';
      else if (v.every((x) => typeof x !== 'object' || x === null)) {
        out += '[';
        v.forEach((x, i) => {
          if (i) out += ', ';
          walk(x, `${ptr}/${i}`, indent);
        });
        out += ']';
      } else {
        out += '[\n';
        v.forEach((x, i) => {
          out += '  '.repeat(indent + 1);
          walk(x, `${ptr}/${i}`, indent + 1);
          out += i + 1 < v.length ? ',\n' : '\n';
        });
        out += '  '.repeat(indent) + ']';
      }
    } else if (v && typeof v === 'object') {
      const keys = Object.keys(v);
      if (keys.length === 0) out += '{}';
      else {
        out += '{\n';
        keys.forEach((k, i) => {
          out += '  '.repeat(indent + 1) + JSON.stringify(k) + ': ';
          walk(v[k], `${ptr}/${esc(k)}`, indent + 1);
          out += i + 1 < keys.length ? ',\n' : '\n';
        });
        out += '  '.repeat(indent) + '}';
      }
    } else {
      out += JSON.stringify(v);
    }
    where.set(ptr, [start, out.length]);
  };
  walk(doc, '', 0);
  return { text: out, where };
}

/** Shows `doc` with the values at `pointers` marked (the nearest enclosing value if a pointer names
 * a member that is missing). */
function echo(doc, pointers = []) {
  const pre = $('echo');
  pre.replaceChildren();
  if (doc === undefined || doc === null) return;
  // what is sent: members without a value are left out, as JSON.stringify leaves them out
  const { text, where } = locate(JSON.parse(JSON.stringify(doc)));
  const ranges = [];
  for (let p of pointers) {
    while (!where.has(p) && p.length) p = p.slice(0, p.lastIndexOf('/'));
    if (where.has(p)) ranges.push(where.get(p));
  }
  ranges.sort((a, b) => a[0] - b[0]);
  const merged = [];
  for (const r of ranges) {
    const last = merged[merged.length - 1];
    if (last && r[0] <= last[1]) last[1] = Math.max(last[1], r[1]);
    else merged.push(r.slice());
  }
  let at = 0;
  for (const [a, b] of merged) {
    pre.append(text.slice(at, a));
    const mark = document.createElement('mark');
    mark.textContent = text.slice(a, b);
    pre.appendChild(mark);
    at = b;
  }
  pre.append(text.slice(at));
  const first = pre.querySelector('mark');
  if (first) first.scrollIntoView({ block: 'nearest' });
}

// ------------------------------------------------------------------------------------------------
// Plots of error and clearance over time
// ------------------------------------------------------------------------------------------------

function setUpPlots() {
  const box = $('plots');
  box.replaceChildren();
  if (!state.rollout) return;
  const label = document.createElement('label');
  label.htmlFor = 'agent-select';
  label.textContent = 'Agent';
  const select = document.createElement('select');
  select.id = 'agent-select';
  state.rollout.agents.forEach((a, i) => {
    const o = document.createElement('option');
    o.value = String(i);
    const saturated = (a.saturated_steps || 0) > 0 ? ` (saturated ${a.saturated_steps} steps)` : '';
    o.textContent = `agent ${i}${a.collided ? ' (collided)' : ''}${a.arrived ? '' : ' (not arrived)'}${saturated}`;
    select.appendChild(o);
  });
  select.value = String(state.selectedAgent);
  select.addEventListener('change', () => {
    state.selectedAgent = Number(select.value);
    drawPlots();
    placeAgents();
  });
  box.append(label, select);
  const of = state.rolloutModel && state.rolloutModel.kind === 'unicycle' ? ' of the look-ahead point q' : '';
  for (const [key, title] of [['error', `tracking error ‖x − p‖${of} (m)`], ['clearance', `clearance${of} in the active cell (m)`]]) {
    const t = document.createElement('p');
    t.className = 'plot-title';
    t.textContent = title;
    const c = document.createElement('canvas');
    c.className = 'plot';
    c.id = `plot-${key}`;
    c.setAttribute('role', 'img');
    c.setAttribute('aria-label', `${title} over time, every agent, the selected one in bold`);
    box.append(t, c);
  }
  drawPlots();
}

function drawPlots() {
  if (!state.rollout) return;
  const agents = state.rollout.agents.filter((a) => a.monitor && a.monitor.length);
  for (const [key, col] of [['error', 0], ['clearance', 1]]) {
    const c = $(`plot-${key}`);
    if (!c) continue;
    const w = (c.width = c.clientWidth || 300);
    const h = (c.height = c.clientHeight || 70);
    const g = c.getContext('2d');
    g.clearRect(0, 0, w, h);
    let lo = Infinity;
    let hi = -Infinity;
    for (const a of agents) for (const m of a.monitor) { lo = Math.min(lo, m[col]); hi = Math.max(hi, m[col]); }
    if (!(hi > lo)) { hi = lo + 1; }
    lo = Math.min(lo, 0);
    const T = state.end || 1;
    const X = (t) => (t / T) * (w - 4) + 2;
    const Y = (v) => h - 2 - ((v - lo) / (hi - lo)) * (h - 4);
    if (lo < 0) {
      g.strokeStyle = '#b3261e';
      g.beginPath();
      g.moveTo(0, Y(0));
      g.lineTo(w, Y(0));
      g.stroke();
    }
    const line = (a, style, width) => {
      g.strokeStyle = style;
      g.lineWidth = width;
      g.beginPath();
      a.monitor.forEach((m, k) => (k ? g.lineTo(X(a.path[k][0]), Y(m[col])) : g.moveTo(X(a.path[k][0]), Y(m[col]))));
      g.stroke();
    };
    for (const a of agents) line(a, 'rgba(90,100,120,0.25)', 1);
    const sel = state.rollout.agents[state.selectedAgent];
    if (sel && sel.monitor && sel.monitor.length) line(sel, '#1f5fbf', 2);
    c.cache = g.getImageData(0, 0, w, h);
  }
  drawCursor();
}

function drawCursor() {
  // each frame moves the cursor only: the curves are a cached image
  for (const key of ['error', 'clearance']) {
    const c = $(`plot-${key}`);
    if (!c || !c.cache) continue;
    const g = c.getContext('2d');
    g.putImageData(c.cache, 0, 0);
    const x = (state.time / (state.end || 1)) * (c.width - 4) + 2;
    g.strokeStyle = '#f0a500';
    g.lineWidth = 1;
    g.beginPath();
    g.moveTo(x, 0);
    g.lineTo(x, c.height);
    g.stroke();
  }
}

// ------------------------------------------------------------------------------------------------
// ROS map_server's map.yaml
// ------------------------------------------------------------------------------------------------

/** A map.yaml's number (YAML's plain decimal forms), or NaN. */
function yamlNumber(text) {
  return /^[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$/.test(text) ? Number(text) : NaN;
}

/**
 * The fields of a ROS map_server map.yaml, read as the CLI reads one (`read_map_yaml` in
 * src/cli.rs): flat `key: value` lines, `#` comments, `origin` a flow list `[x, y, yaw]`, `negate`
 * 0/1 (any integer, non-zero set) or true/false, `mode` trinary/scale/raw; keys other than
 * map_server's are ignored, as the CLI ignores them. Strict otherwise: a line it cannot read, a key
 * given twice, a value of the wrong kind, or a missing `image`, `resolution` or `origin` throws an
 * Error whose message names `name` and the line. Absent thresholds stay absent (the service's
 * defaults are the CLI's).
 */
export function parseMapYaml(text, name = 'map.yaml') {
  const values = new Map();
  const lines = text.split(/\r?\n/);
  lines.forEach((raw, i) => {
    const n = i + 1;
    const bad = (why) => new Error(`${name}, line ${n} (${JSON.stringify(raw.trim())}): ${why}`);
    if (/^\s*(#.*)?$/.test(raw) || /^(---|\.\.\.)\s*$/.test(raw)) return;
    const m = raw.match(/^([A-Za-z_][A-Za-z0-9_]*)\s*:(?:\s+(.*?))?\s*$/);
    if (!m) throw bad('not a flat `key: value` line');
    const [, key] = m;
    let value = m[2] === undefined ? '' : m[2];
    // the value: a quoted string, or plain text up to a comment (` #`)
    const quoted = value.match(/^(?:'((?:[^']|'')*)'|"([^"\\]*)")\s*(#.*)?$/);
    if (quoted) value = { text: quoted[1] !== undefined ? quoted[1].replace(/''/g, "'") : quoted[2] };
    else if (/^['"]/.test(value)) throw bad('a quoted value that does not close');
    else value = value.replace(/\s+#.*$/, '');
    if (values.has(key)) throw bad(`\`${key}\` is given twice (first on line ${values.get(key).line})`);
    values.set(key, { value, line: n, bad });
  });
  const get = (key) => values.get(key);
  const need = (key) => {
    const v = get(key);
    if (!v) throw new Error(`${name}: no \`${key}\` (a map.yaml gives image, resolution and origin)`);
    return v;
  };
  const plain = (v) => (typeof v.value === 'string' ? v.value : v.value.text);
  const number = (v) => {
    const x = typeof v.value === 'string' ? yamlNumber(v.value) : NaN;
    if (!Number.isFinite(x)) throw v.bad('not a number');
    return x;
  };
  const image = need('image');
  if (!plain(image)) throw image.bad('no image file named');
  const grid = { image: plain(image) };
  grid.resolution = number(need('resolution'));
  const origin = need('origin');
  const list = typeof origin.value === 'string' && origin.value.match(/^\[(.*)\]$/);
  if (!list) throw origin.bad('`origin` is not a list `[x, y, yaw]`');
  grid.origin = list[1].split(',').map((t) => yamlNumber(t.trim()));
  if (grid.origin.length !== 3 || !grid.origin.every(Number.isFinite)) throw origin.bad('`origin` is not three numbers `[x, y, yaw]`');
  const negate = get('negate');
  if (negate) {
    const t = plain(negate);
    if (typeof negate.value === 'string' && /^[-+]?\d+$/.test(t)) grid.negate = Number(t) !== 0;
    else if (typeof negate.value === 'string' && (t === 'true' || t === 'false')) grid.negate = t === 'true';
    else throw negate.bad('`negate` is not 0, 1, true or false');
  } else {
    grid.negate = false;
  }
  for (const key of ['occupied_thresh', 'free_thresh']) if (get(key)) grid[key] = number(get(key));
  const mode = get('mode');
  if (mode) {
    const t = plain(mode);
    if (!['trinary', 'scale', 'raw'].includes(t)) throw mode.bad('`mode` is not trinary, scale or raw');
    grid.mode = t;
  }
  return grid;
}

/** A file's bytes as base64 (the standard alphabet, padded: what the service reads). */
async function fileBase64(file) {
  const bytes = new Uint8Array(await file.arrayBuffer());
  let binary = '';
  for (let i = 0; i < bytes.length; i += 0x8000) binary += String.fromCharCode(...bytes.subarray(i, i + 0x8000));
  return btoa(binary);
}

/** The map document of a map.yaml and its image, found by name among `files`: the document the
 * service takes, `{"map": {"occupancy_grid": …}}` with the image inline (what the CLI sends for a
 * map.yaml). Throws an Error with a message to show. */
async function mapYamlDocument(yaml, files) {
  const grid = parseMapYaml(await yaml.text(), yaml.name);
  const wanted = grid.image.split(/[\\/]/).pop();
  const image = files.find((f) => f !== yaml && f.name === wanted);
  if (!image) {
    throw new Error(`${yaml.name} names the image ${wanted}, which is not among the selected files: select ${yaml.name} and ${wanted} together.`);
  }
  grid.image = await fileBase64(image);
  return { map: { occupancy_grid: grid } };
}

// ------------------------------------------------------------------------------------------------
// Loading, planning, solving, rolling out
// ------------------------------------------------------------------------------------------------

/** A new view generation: answers to requests of an older one are dropped when they arrive. */
function newGeneration() {
  state.generation = (state.generation || 0) + 1;
  return state.generation;
}

const stale = (generation) => generation !== state.generation;

// POSTs `body` to `path` with the button `button` disabled while it is out, saying `busy`. Returns
// the answer when it is ok and still the latest request's, after clearing the earlier answers (the
// decomposition is kept); else null, after showing a refusal.
async function send(button, path, body, busy) {
  state.sent = body;
  clearError();
  echo(body);
  status(busy);
  $(button).disabled = true;
  const generation = newGeneration();
  const decomposition = state.decomposition;
  const res = await api('POST', path, body).finally(() => ($(button).disabled = false));
  if (stale(generation)) return null;
  if (!res.ok) {
    showError(res, body);
    return null;
  }
  clearAnswers();
  state.decomposition = decomposition;
  return res;
}

function reset() {
  newGeneration();
  setPlaying(false);
  $('time').max = '0';
  state.plan = null;
  state.solved = null;
  state.shown = null;
  state.decomposition = null;
  state.rollout = null;
  state.selectedCell = null;
  state.fleet = null;
  state.fleetRollout = null;
  state.fleetRobots = [];
  state.pendingStart = null;
  renderFleetTable();
  state.time = 0;
  state.end = 0;
  state.playing = false;
  $('plots').replaceChildren();
  $('cell-info').replaceChildren();
  clearError();
}

/** Takes any of the documents the viewer knows: a map, a plan request, a scenario, a rollout
 * request (its scenario). */
async function loadDocument(doc, example = '') {
  reset();
  state.example = example;
  $('document').value = JSON.stringify(doc, null, 1).slice(0, 200000);
  if (doc && (doc.map || doc.boundary || doc.type || doc.occupancy_grid) && !doc.segments) {
    const request = doc.map ? doc : { map: doc };
    state.kind = 'map';
    state.map = request.map;
    state.scenario = null;
    state.base = {};
    for (const k of Object.keys(request)) if (!['map', 'start', 'goal', 'speed', 'robots'].includes(k)) state.base[k] = request[k];
    // a fleet request's robots, kept with every member they have (speed, parameters, priority)
    state.fleetRobots = Array.isArray(request.robots) ? request.robots.map((r) => Object.assign({}, r)) : [];
    if (state.fleetRobots.length) $('click-mode').value = 'fleet';
    renderFleetTable();
    state.start = request.start || null;
    state.goal = request.goal || null;
    state.gridPicture = request.map && request.map.occupancy_grid ? await gridPicture(request.map.occupancy_grid) : null;
    if (request.speed) $('speed').value = request.speed;
    const p = request.parameters || {};
    if (p.clearance !== undefined) $('clearance').value = p.clearance;
    if (p.max_speed !== undefined) $('max-speed').value = p.max_speed;
    if (p.certificate) $('certificate').value = p.certificate;
    if (p.tube_radius !== undefined) $('tube-radius').value = p.tube_radius;
    if (p.disturbance_bound !== undefined) $('disturbance').value = p.disturbance_bound;
    syncInputs();
    draw();
    echo(request);
    // a refused map keeps the service's problem in the status line (planning on it would be
    // refused the same way)
    if (!(await decompose())) return;
    if (state.start && state.goal) await plan();
    else if (state.fleetRobots.length) await planFleet();
    else status(`${state.decomposition.cells.length} cells cover the free space: click the map for the start, then for the goal.`);
    return;
  }
  const scenario = doc && doc.scenario && doc.scenario.segments ? doc.scenario : doc;
  if (scenario && Array.isArray(scenario.cells) && Array.isArray(scenario.segments)) {
    state.kind = 'scenario';
    state.map = null;
    state.scenario = scenario;
    state.start = null;
    state.goal = null;
    syncInputs();
    await solve();
    return;
  }
  status('The document is neither a map, a plan request nor a scenario.');
}

async function decompose(tell = true) {
  const body = { map: state.map };
  if (tell) status('Decomposing…');
  const generation = state.generation;
  const res = await api('POST', '/v1/decompose', body);
  if (stale(generation)) return false;
  if (!res.ok) {
    state.sent = body;
    showError(res, body);
    return false;
  }
  state.decomposition = res.json;
  draw();
  if (tell) status(`${res.json.cells.length} cells cover the free space.`);
  return true;
}

function planRequest() {
  const num = formNumber;
  const parameters = Object.assign({}, state.base.parameters || {});
  parameters.clearance = num('clearance');
  parameters.disturbance_bound = num('disturbance');
  const maxSpeed = num('max-speed');
  if (maxSpeed === undefined) delete parameters.max_speed;
  else parameters.max_speed = maxSpeed;
  parameters.certificate = $('certificate').value;
  if (parameters.certificate === 'tube') parameters.tube_radius = num('tube-radius');
  else delete parameters.tube_radius;
  return Object.assign({}, state.base, { map: state.map, start: state.start, goal: state.goal, speed: num('speed'), parameters });
}

async function plan() {
  if (!state.map || !state.start || !state.goal) {
    status('A map, a start and a goal are needed to plan.');
    return;
  }
  const res = await send('plan', '/v1/plan', planRequest(), 'Planning…');
  if (!res) return;
  state.plan = res.json;
  state.solved = res.json.result;
  state.shown = res.json.scenario;
  draw();
  showSummary();
  status(`Planned: ${res.json.result.status}, ${res.json.scenario.segments.length} segments.`);
  updateLink();
  if (!state.decomposition) await decompose(false);
}

async function solve() {
  const body = state.scenario;
  state.sent = body;
  clearError();
  echo(body);
  status('Solving…');
  const generation = state.generation;
  const res = await api('POST', '/v1/scenarios', body);
  if (stale(generation)) return;
  if (!res.ok) {
    showError(res, body);
    return;
  }
  state.solved = res.json;
  state.shown = body;
  draw();
  showSummary();
  status(`Solved: ${res.json.status}.`);
  updateLink();
}

/** The rollout's `model` (a unicycle's, with its wheel limits when given; none for the default
 * integrator) and `noise` (uniform, when its bound is positive), from the form. */
function modelAndNoise(seed) {
  const out = {};
  if ($('model').value === 'unicycle') {
    out.model = { kind: 'unicycle', lookahead: Number($('lookahead').value) };
    // the wheels' limits, when given: the answer then counts each agent's saturated steps
    for (const [id, key] of [['wheel-speed', 'max_speed'], ['turn-rate', 'max_turn_rate']]) {
      const v = $(id).value.trim();
      if (v !== '') out.model[key] = Number(v);
    }
  }
  const noise = Number($('noise').value);
  if (noise > 0) out.noise = { kind: 'uniform', bound: noise, seed };
  return out;
}

/** Whether the scenario shown is certified with a tube certificate (its parameters say so). */
function tubeCertified() {
  const p = (state.shown && state.shown.parameters) || {};
  return p.certificate === 'tube';
}

async function rollout() {
  if (state.fleet) {
    await rolloutFleet();
    return;
  }
  if (!state.solved) {
    status('Plan or solve first.');
    return;
  }
  const count = Math.round(Number($('agents').value));
  const seed = Math.round(Number($('seed').value));
  const body = { random_agents: { count, seed }, monitor: true, sample_every: 5 };
  // a tube certificate covers starts within the tube radius of the reference only: draw them there
  // (the default region, the shrunk cells, puts most agents outside the certificate)
  if (tubeCertified()) body.random_agents.region = 'tube';
  Object.assign(body, modelAndNoise(seed));
  state.sent = body;
  clearError();
  echo(body);
  status('Rolling out…');
  $('rollout').disabled = true;
  const generation = state.generation;
  const res = await api('POST', `/v1/scenarios/${state.solved.id}/rollouts`, body).finally(() => ($('rollout').disabled = false));
  if (stale(generation)) return;
  if (!res.ok) {
    showError(res, body);
    return;
  }
  state.rollout = res.json;
  state.rolloutModel = body.model || { kind: 'integrator' };
  state.end = Math.max(...res.json.agents.filter((a) => a.path.length).map((a) => a.path[a.path.length - 1][0]), 0);
  $('time').max = String(Math.ceil(state.end * 100) / 100); // the slider's steps reach the end
  state.time = 0;
  draw();
  showSummary();
  setUpPlots();
  const unicycle = state.rolloutModel.kind === 'unicycle' ? ' (unicycles: the certificate is for their look-ahead points, see the note)' : '';
  status(`${res.json.summary.agents} agents: ${res.json.summary.arrived} arrived, ${res.json.summary.collisions} collided${unicycle}.`);
}

/**
 * What a certificate covers for a unicycle, which is steered through its look-ahead point q, ℓ
 * ahead of its axle (docs/method.md §6): the certificate holds for q, which keeps `clearance` c off
 * the walls; the body is within its radius + ℓ of q, so it comes up to ℓ closer to a wall than q
 * does, and is kept off the walls only when c is at least the body radius plus ℓ. Null for a point.
 */
export function lookaheadNote(model, clearance, saturated = false) {
  if (!model || model.kind !== 'unicycle') return null;
  const l = model.lookahead;
  const c = clearance || 0;
  let note = `For the look-ahead point only: the certificate holds for the point q, ℓ = ${fmt(l)} m ahead of the axle `
    + `(the dots and paths drawn, and every clearance and collision counted), which keeps clearance ${fmt(c)} m off the walls. `
    + `The body is within its radius + ℓ of q, so it can come ℓ = ${fmt(l)} m closer to a wall than q: `
    + `it is kept off the walls only if clearance ≥ the body radius + ℓ.`;
  if (c < l) note += ` Here clearance < ℓ: even the axle can reach a wall (it keeps only c − ℓ = ${fmt(c - l)} m).`;
  if (saturated) note += ' And a step whose wheel command was clipped (saturated_steps) is outside the certificate.';
  return note;
}

// ------------------------------------------------------------------------------------------------
// Fleets
// ------------------------------------------------------------------------------------------------

const PALETTE = ['#1f77b4', '#d62728', '#2ca02c', '#9467bd', '#ff7f0e', '#17becf', '#8c564b', '#e377c2', '#bcbd22', '#7f7f7f'];

/** Robot `i`'s colour: ten distinct ones, then hues a golden angle apart. */
export function robotColour(i) {
  return i < PALETTE.length ? PALETTE[i] : `hsl(${Math.round((i * 137.508) % 360)}, 70%, 40%)`;
}

const isPoint = (p) => Array.isArray(p) && p.length === 2 && p.every((x) => typeof x === 'number' && Number.isFinite(x));

/**
 * A robot's own reference time at shared time `t` (docs/fleets.md): it rests at its start until
 * `start_delay`, its clock stops during each hold `{t, duration}`, and it runs at rate 1 otherwise.
 * With what it is doing: `waits` (before its start delay), `holds`, `moves` or `parked` (after its
 * plan's end, `total`).
 */
export function fleetClock(schedule, total, t) {
  const delay = schedule.start_delay || 0;
  let local = t - delay;
  let doing = t < delay ? 'waits' : 'moves';
  for (const h of schedule.holds || []) {
    local -= Math.min(Math.max(t - h.t, 0), h.duration);
    if (t >= h.t && t < h.t + h.duration) doing = 'holds';
  }
  local = Math.max(local, 0);
  if (doing === 'moves' && local >= total) doing = 'parked';
  return { local: Math.min(local, total), doing };
}

/** The point of a reference (its segments one after the other) at its own time `local`. */
function referenceAt(segments, local) {
  let t0 = 0;
  for (const s of segments) {
    if (local <= t0 + s.duration) return bezier(s.control_points, s.duration > 0 ? Math.max(local - t0, 0) / s.duration : 1);
    t0 += s.duration;
  }
  const last = segments[segments.length - 1].control_points;
  return last[last.length - 1];
}

const segmentsTotal = (segments) => segments.reduce((t, s) => t + s.duration, 0);

/** Text in map coordinates (the world is flipped, y up: the text is flipped back). */
function label(text, at, size, attrs, parent) {
  const t = el('text', Object.assign({ class: 'fleet-label', transform: `translate(${at[0]},${at[1]}) scale(1,-1)`, 'font-size': size }, attrs), parent);
  t.textContent = text;
  return t;
}

/** Every robot entered (a ring at its start, a diamond at its goal, in its colour, with its id);
 * of a planned fleet also every robot's route and tube, its holds (a square at the switching
 * point, labelled with its length and shared-clock time) and the robot itself, a disc of its
 * clearance on its reference at the current time. */
function drawFleet() {
  if (!world || (!state.fleetRobots.length && !state.fleet && !state.pendingStart)) return;
  const g = el('g', { id: 'fleet' }, world);
  const u = state.unit;
  const answered = state.fleet ? state.fleet.robots : [];
  answered.forEach((r, i) => {
    const colour = robotColour(i);
    const sc = r.plan.scenario;
    const d = referencePath(sc.segments);
    const route = el('g', { class: 'fleet-route', 'data-robot': r.id }, g);
    const rho = (sc.parameters || {}).tube_radius;
    if (rho > 0) el('path', { class: 'fleet-tube', d, stroke: colour, 'stroke-width': 2 * rho }, route);
    el('path', { class: 'fleet-reference', d, stroke: colour }, route);
    for (const h of r.schedule.holds) {
      const cp = sc.segments[h.segment].control_points;
      const p = cp[cp.length - 1];
      const sq = el('rect', { class: 'fleet-hold', x: p[0] - 4 * u, y: p[1] - 4 * u, width: 8 * u, height: 8 * u, fill: colour, 'data-robot': r.id, 'data-segment': String(h.segment) }, route);
      const text = `${r.id} holds ${h.duration.toFixed(2)} s at t = ${h.t.toFixed(2)} s`;
      el('title', {}, sq).textContent = text;
      label(`holds ${h.duration.toFixed(2)} s at t = ${h.t.toFixed(2)} s`, [p[0] + 6 * u, p[1] - 3 * u], 10 * u, { fill: colour }, route);
    }
  });
  const colourOf = (id, i) => {
    const k = answered.findIndex((r) => r.id === id);
    return robotColour(k >= 0 ? k : i);
  };
  state.fleetRobots.forEach((r, i) => {
    const colour = colourOf(r.id, i);
    if (isPoint(r.start)) {
      el('circle', { class: 'fleet-start', cx: r.start[0], cy: r.start[1], r: 6 * u, stroke: colour, 'data-robot': String(r.id) }, g);
      label(String(r.id), [r.start[0] + 8 * u, r.start[1] + 6 * u], 12 * u, { fill: colour }, g);
    }
    if (isPoint(r.goal)) {
      const [x, y] = r.goal;
      const k = 6 * u;
      el('polygon', { class: 'fleet-goal', points: points([[x, y - k], [x + k, y], [x, y + k], [x - k, y]]), stroke: colour, 'data-robot': String(r.id) }, g);
    }
  });
  if (state.pendingStart) el('circle', { class: 'fleet-pending', cx: state.pendingStart[0], cy: state.pendingStart[1], r: 6 * u, id: 'fleet-pending' }, g);
  const sim = state.fleetRollout;
  const touched = new Set();
  if (sim) for (const pr of sim.pairs) if (pr.min_distance < 0) touched.add(pr.a).add(pr.b);
  answered.forEach((r, i) => {
    const colour = robotColour(i);
    const c = (r.plan.scenario.parameters || {}).clearance;
    if (sim) el('circle', { class: 'fleet-ref', r: 3 * u, stroke: colour, 'data-robot': r.id }, g);
    const disc = el('circle', { class: 'fleet-robot', r: c > 0 ? c : 4 * u, fill: colour, stroke: colour, 'data-robot': r.id }, g);
    // a simulated robot that touched a wall or another robot is outlined red for the whole run
    if (sim && ((sim.robots[i] && sim.robots[i].collided) || touched.has(r.id))) disc.classList.add('contact');
  });
  placeFleet();
}

/** Moves every planned robot to its reference at the current time, and marks the ones holding. */
function placeFleet() {
  state.fleetPositions = [];
  if (!state.fleet) return;
  const discs = document.querySelectorAll('#fleet .fleet-robot');
  const refs = document.querySelectorAll('#fleet .fleet-ref');
  const sim = state.fleetRollout;
  state.fleet.robots.forEach((r, i) => {
    const segments = r.plan.scenario.segments;
    const { local, doing } = fleetClock(r.schedule, segmentsTotal(segments), state.time);
    const ref = referenceAt(segments, local);
    // simulated: the robot where its path is (linear between samples), its reference a ring
    const path = sim && sim.robots[i] && sim.robots[i].path;
    const p = path && path.length ? pathAt(path, state.time) : ref;
    state.fleetPositions[i] = p;
    if (refs[i]) {
      refs[i].setAttribute('cx', ref[0]);
      refs[i].setAttribute('cy', ref[1]);
    }
    const disc = discs[i];
    if (!disc) return;
    disc.setAttribute('cx', p[0]);
    disc.setAttribute('cy', p[1]);
    disc.dataset.doing = doing;
    disc.classList.toggle('holding', doing === 'holds' || doing === 'waits');
  });
}

function formNumber(id) {
  const v = $(id).value.trim();
  return v === '' ? undefined : Number(v);
}

/** The fleet request: the current map, the form's speed and parameters with the tube certificate
 * (a fleet needs one), and the robots as entered. */
function fleetRequest() {
  const p = planRequest();
  const parameters = Object.assign({}, p.parameters, { certificate: 'tube', tube_radius: formNumber('tube-radius') });
  delete parameters.barrier_rate; // a cell certificate's; refused with a tube
  const body = { map: state.map, speed: p.speed, parameters, robots: state.fleetRobots.map((r) => Object.assign({}, r)) };
  if (state.base.dynamics) body.dynamics = state.base.dynamics;
  return body;
}

/** The robots' list changed: a fleet answered for another list is no longer shown. An edit in the
 * table leaves the table as it is (and the focus where it is); an added or removed robot redraws it. */
function fleetChanged(rerender = true) {
  if (state.fleet) {
    setPlaying(false);
    state.fleet = null;
    state.fleetRollout = null;
    state.end = 0;
    $('time').max = '0';
    showSummary();
  }
  if (rerender) renderFleetTable();
  draw();
}

function addRobot(start, goal) {
  const ids = new Set(state.fleetRobots.map((r) => String(r.id)));
  let k = state.fleetRobots.length + 1;
  while (ids.has(`r${k}`)) k++;
  state.fleetRobots.push({ id: `r${k}`, start, goal });
  fleetChanged();
}

function renderFleetTable() {
  const body = $('fleet-robots');
  body.replaceChildren();
  state.fleetRobots.forEach((r, i) => {
    const tr = body.insertRow();
    tr.dataset.robot = String(i);
    const input = (name, value, set, type = 'number') => {
      const e = document.createElement('input');
      e.type = type;
      if (type === 'number') e.step = 'any';
      e.className = `fleet-${name}`;
      e.value = value === null || value === undefined ? '' : String(value);
      e.setAttribute('aria-label', `robot ${i + 1}: ${name.replace('-', ' ')}`);
      e.addEventListener('change', () => {
        set(e.value.trim());
        fleetChanged(false);
      });
      tr.insertCell().appendChild(e);
      return e;
    };
    const coord = (key, k) => (v) => {
      const p = Array.isArray(r[key]) ? r[key].slice(0, 2) : [null, null];
      p[k] = v === '' ? null : Number(v);
      r[key] = p;
    };
    input('id', r.id, (v) => (r.id = v), 'text').style.borderLeft = `4px solid ${robotColour(i)}`;
    input('start-x', r.start && r.start[0], coord('start', 0));
    input('start-y', r.start && r.start[1], coord('start', 1));
    input('goal-x', r.goal && r.goal[0], coord('goal', 0));
    input('goal-y', r.goal && r.goal[1], coord('goal', 1));
    const remove = document.createElement('button');
    remove.type = 'button';
    remove.className = 'fleet-remove';
    remove.textContent = '×';
    remove.setAttribute('aria-label', `remove robot ${i + 1}`);
    remove.addEventListener('click', () => {
      state.fleetRobots.splice(i, 1);
      fleetChanged();
    });
    tr.insertCell().appendChild(remove);
  });
}

/** Simulates the fleet shown, every robot together on the shared clock with its schedule
 * (`POST /v1/fleet/rollouts`), each starting within its tube (what its certificate covers). */
async function rolloutFleet() {
  const seed = Math.round(Number($('seed').value));
  const rollout = Object.assign({ start: 'tube', seed, sample_every: 5 }, modelAndNoise(seed));
  const body = { fleet: state.fleet, rollout };
  state.sent = body;
  clearError();
  // the fleet answer sent back is long (every robot's scenario and gains): it is shown elided
  echo({ fleet: '(the /v1/fleet/plan answer shown)', rollout });
  status('Rolling out the fleet…');
  $('rollout').disabled = true;
  const generation = state.generation;
  const res = await api('POST', '/v1/fleet/rollouts', body).finally(() => ($('rollout').disabled = false));
  if (stale(generation)) return;
  if (!res.ok) {
    showError(res, { fleet: '(the /v1/fleet/plan answer shown)', rollout });
    return;
  }
  setPlaying(false);
  state.fleetRollout = res.json;
  state.rolloutModel = rollout.model || { kind: 'integrator' };
  const ends = res.json.robots.filter((r) => r.path.length).map((r) => r.path[r.path.length - 1][0]);
  state.end = Math.max(...ends, ...state.fleet.robots.map((r) => r.arrival), 0);
  $('time').max = String(Math.ceil(state.end * 100) / 100);
  state.time = 0;
  draw();
  showSummary();
  const r = res.json.summary;
  status(`The fleet simulated: ${r.arrived} of ${res.json.robots.length} arrived, ${r.wall_collisions} wall collisions, ${r.robot_contacts} robot contacts.`);
}

async function planFleet() {
  if (state.kind !== 'map' || !state.map) {
    status('A fleet is planned on a map: load one first.');
    return;
  }
  if (!state.fleetRobots.length) {
    status('Add robots first: choose "a new robot\'s start, then its goal" and click the map, or Add a robot and type its start and goal.');
    return;
  }
  const body = fleetRequest();
  const res = await send('fleet-plan', '/v1/fleet/plan', body, `Planning a fleet of ${body.robots.length}…`);
  if (!res) return;
  state.fleet = res.json;
  state.end = Math.max(...res.json.robots.map((r) => r.arrival), 0);
  $('time').max = String(Math.ceil(state.end * 100) / 100); // the slider's steps reach the end
  draw();
  showSummary();
  const holds = res.json.robots.reduce((n, r) => n + r.schedule.holds.length, 0);
  const sep = res.json.separation;
  status(`Fleet planned: ${res.json.robots.length} robots, makespan ${fmt(res.json.quality.makespan)} s, ${holds} holds${sep ? `, smallest margin ${fmt(sep.min_margin)} m` : ''}: Play runs them on their schedules.`);
  updateLink();
  if (!state.decomposition) await decompose(false);
}

// ------------------------------------------------------------------------------------------------
// Animation
// ------------------------------------------------------------------------------------------------

function frame(now) {
  if (!state.playing) return;
  const dt = state.lastFrame ? (now - state.lastFrame) / 1000 : 0;
  state.lastFrame = now;
  state.frames += 1;
  state.time = Math.min(state.time + dt * Number($('rate').value), state.end);
  placeAgents();
  if (state.time >= state.end) {
    setPlaying(false);
    return;
  }
  requestAnimationFrame(frame);
}

function setPlaying(on) {
  state.playing = on && (!!state.rollout || !!state.fleet);
  $('play').textContent = state.playing ? 'Pause' : 'Play';
  $('play').setAttribute('aria-pressed', String(state.playing));
  if (state.playing) {
    if (state.time >= state.end) state.time = 0;
    state.lastFrame = 0;
    requestAnimationFrame(frame);
  }
}

// ------------------------------------------------------------------------------------------------
// Inputs, links, events
// ------------------------------------------------------------------------------------------------

function syncInputs() {
  const set = (id, v) => ($(id).value = v === null || v === undefined ? '' : String(v));
  set('start-x', state.start && state.start[0]);
  set('start-y', state.start && state.start[1]);
  set('goal-x', state.goal && state.goal[0]);
  set('goal-y', state.goal && state.goal[1]);
}

function readPoint(xId, yId) {
  const x = $(xId).value.trim();
  const y = $(yId).value.trim();
  return x === '' || y === '' ? null : [Number(x), Number(y)];
}

const FORM = ['clearance', 'speed', 'max-speed', 'certificate', 'tube-radius', 'disturbance', 'agents', 'model', 'lookahead', 'wheel-speed', 'turn-rate', 'noise', 'seed'];

function viewState() {
  const v = { start: state.start, goal: state.goal, form: {} };
  for (const id of FORM) v.form[id] = $(id).value;
  if (state.example) v.example = state.example;
  else if (state.kind === 'scenario') v.document = state.scenario;
  else if (state.map) v.document = Object.assign({}, state.base, { map: state.map });
  if (state.fleetRobots.length) v.robots = state.fleetRobots;
  return v;
}

function updateLink() {
  const v = viewState();
  const hash = '#' + encodeURIComponent(JSON.stringify(v));
  if (hash.length >= 60000) return null;
  history.replaceState(null, '', hash);
  return hash;
}

async function restore(hash) {
  let v;
  try {
    v = JSON.parse(decodeURIComponent(hash.slice(1)));
  } catch (_) {
    return false;
  }
  if (!v || typeof v !== 'object') return false;
  for (const [key, value] of Object.entries(v.form || {})) {
    const id = key === 'radius' ? 'clearance' : key; // links made before the field had the API's name
    if (FORM.includes(id) && (typeof value === 'string' || typeof value === 'number')) $(id).value = String(value);
  }
  let doc = v.document;
  if (v.example) {
    $('example').value = v.example;
    doc = await fetchExample(v.example);
  }
  if (!doc) return false;
  if (doc.segments === undefined && v.start && v.goal) {
    doc = Object.assign({}, doc.map ? doc : { map: doc }, { start: v.start, goal: v.goal });
  }
  if (doc.segments === undefined && Array.isArray(v.robots)) doc = Object.assign({}, doc.map ? doc : { map: doc }, { robots: v.robots });
  await loadDocument(doc, v.example || '');
  return true;
}

async function fetchExample(name) {
  const res = await api('GET', `/viewer/examples/${name}.json`);
  if (!res.ok) {
    status(`No example ${name}.`);
    return null;
  }
  return res.json;
}

function mapPoint(event) {
  if (!world) return null;
  const svg = $('view');
  const pt = svg.createSVGPoint();
  pt.x = event.clientX;
  pt.y = event.clientY;
  const p = pt.matrixTransform(world.getScreenCTM().inverse());
  return [Number(p.x.toFixed(4)), Number(p.y.toFixed(4))];
}

function wire() {
  $('example').addEventListener('change', async () => {
    const name = $('example').value;
    if (!name) return;
    const doc = await fetchExample(name);
    if (doc) await loadDocument(doc, name);
  });
  $('file').addEventListener('change', async () => {
    const files = Array.from($('file').files);
    if (!files.length) return;
    const yamls = files.filter((f) => /\.ya?ml$/i.test(f.name));
    if (yamls.length > 1) {
      status(`Select one map.yaml at a time (with its image): ${yamls.map((f) => f.name).join(', ')} were selected.`);
      return;
    }
    if (yamls.length === 1) {
      let doc;
      try {
        doc = await mapYamlDocument(yamls[0], files);
      } catch (e) {
        status(e.message);
        return;
      }
      await loadDocument(doc);
      return;
    }
    const image = files.find((f) => /\.(pgm|png)$/i.test(f.name));
    if (image) {
      status(`${image.name} is a map image: select its map.yaml together with it (the yaml gives the resolution and origin).`);
      return;
    }
    if (files.length > 1) {
      status('Select one JSON document, or a map.yaml together with its image.');
      return;
    }
    const f = files[0];
    try {
      await loadDocument(JSON.parse(await f.text()));
    } catch (e) {
      status(`${f.name} is not JSON: ${e.message}`);
    }
  });
  $('load').addEventListener('click', async () => {
    try {
      await loadDocument(JSON.parse($('document').value));
    } catch (e) {
      status(`The document is not JSON: ${e.message}`);
    }
  });
  $('view').addEventListener('click', async (e) => {
    if (state.kind !== 'map') return;
    const p = mapPoint(e);
    if (!p) return;
    if ($('click-mode').value === 'fleet') {
      // a robot's start, then its goal: the second click adds the robot
      if (!state.pendingStart) {
        state.pendingStart = p;
        draw();
        status(`A robot's start (${p[0]}, ${p[1]}): now click its goal.`);
      } else {
        const start = state.pendingStart;
        state.pendingStart = null;
        addRobot(start, p);
        status(`Robot ${state.fleetRobots[state.fleetRobots.length - 1].id} added: ${state.fleetRobots.length} robots. Click for another, or Plan the fleet.`);
      }
      return;
    }
    if (!state.start || state.goal) {
      newGeneration();
      state.start = p;
      state.goal = null;
      state.plan = null;
      state.solved = null;
      state.shown = null;
      state.rollout = null;
      syncInputs();
      draw();
      showSummary();
      status(`Start (${p[0]}, ${p[1]}): now click the goal.`);
    } else {
      state.goal = p;
      syncInputs();
      draw();
      await plan();
    }
  });
  for (const [x, y, key] of [['start-x', 'start-y', 'start'], ['goal-x', 'goal-y', 'goal']]) {
    for (const id of [x, y]) {
      $(id).addEventListener('change', () => {
        state[key] = readPoint(x, y);
        draw();
      });
    }
  }
  $('plan').addEventListener('click', plan);
  $('fleet-plan').addEventListener('click', planFleet);
  $('fleet-add').addEventListener('click', () => {
    // from the typed start and goal, when given: then edit the row
    addRobot(readPoint('start-x', 'start-y'), readPoint('goal-x', 'goal-y'));
  });
  $('click-mode').addEventListener('change', () => {
    state.pendingStart = null;
    draw();
  });
  $('show-cells').addEventListener('change', () => {
    const g = $('cells');
    if (!g) return;
    if ($('show-cells').checked) g.removeAttribute('display');
    else g.setAttribute('display', 'none');
  });
  $('rollout').addEventListener('click', rollout);
  $('play').addEventListener('click', () => setPlaying(!state.playing));
  $('time').addEventListener('input', () => {
    state.time = Number($('time').value);
    placeAgents();
  });
  $('link').addEventListener('click', async () => {
    const hash = updateLink();
    if (!hash) {
      status('The view is too large for a link: use Download the request instead.');
      return;
    }
    const url = location.origin + location.pathname + hash;
    try {
      await navigator.clipboard.writeText(url);
      status('A link to this view is in the clipboard (and in the address bar).');
    } catch (_) {
      status('The link to this view is in the address bar.');
    }
  });
  $('download').addEventListener('click', () => {
    const fleet = state.kind === 'map' && state.fleet;
    const doc = state.kind === 'scenario' ? state.scenario : fleet ? fleetRequest() : planRequest();
    const blob = new Blob([JSON.stringify(doc, null, 2)], { type: 'application/json' });
    const a = document.createElement('a');
    a.href = URL.createObjectURL(blob);
    a.download = state.kind === 'scenario' ? 'scenario.json' : fleet ? 'fleet-request.json' : 'plan-request.json';
    a.click();
    URL.revokeObjectURL(a.href);
  });
  window.addEventListener('resize', () => {
    drawAgents();
    drawPlots();
  });
}

wire();
if (location.hash.length > 1) {
  restore(location.hash)
    .catch(() => false)
    .then((ok) => ok || status('The link could not be opened: choose an example or load a document.'));
} else {
  status('Choose an example or load a document.');
}
