// The map page: wires the form, the canvas and the API together.
// State lives in `state`; window.costMap exposes it (and the view) to tests and to curious
// users in the console.

import * as api from './api.js';
import * as fmt from './format.js';
import * as files from './export.js';
import {
  AlternativesLayer, COLOURS, markerScale, ObstaclesLayer, ReachLayer, ReliefLayer, RouteLayer,
  ScaleLayer, TerrainLayer,
} from './layers.js';
import { lonLatOf } from './lonlat.js';
import { View } from './view.js';

const $ = (id) => document.getElementById(id);
const canvas = $('canvas');
const view = new View(canvas);
const terrain = new TerrainLayer();
const route = new RouteLayer();
const alternatives = new AlternativesLayer();
const reach = new ReachLayer();
const relief = new ReliefLayer();
const scale = new ScaleLayer();
const obstacles = new ObstaclesLayer();
const layers = [terrain, relief, obstacles, reach, alternatives, route, scale]; // bottom to top
const NO_GO_RGB = [52, 73, 94]; // the service's NO-GO colour (map.css --no-go)

const MAX_PREVIEW_PX = 4096; // the service's limit on a picture side
const state = {
  rasters: [],
  raster: null,
  scenario: null, // the scenario every request and the preview are on (null: none)
  meta: null,
  start: null,
  destination: null,
  results: {},
  computing: false,
  computed: 0, // how many computations have finished (tests wait on it)
  previews: 0, // how many previews have been drawn
  reliefs: 0, // how many relief pictures have been drawn
  land: null, // bbox of the raster's passable ground (the first view)
  lonLat: null, // (x, y) -> [lon, lat] for the raster's CRS, when known
  exported: null, // the last file handed out: {filename, text}
  frames: 0, // how many times the canvas has been painted
  computedAtFrame: 0,
  ready: false,
};
window.costMap = {
  view, state, layers, relief, obstacles,
  mapToScreen: (x, y) => view.mapToScreen(x, y),
  screenToMap: (sx, sy) => view.screenToMap(sx, sy),
  markerScale: () => markerScale(view),
  lonLat: (x, y) => state.lonLat?.(x, y) ?? null,
};

// -- drawing ---------------------------------------------------------------------------

let frameAsked = false;
function redraw() {
  if (frameAsked) return;
  frameAsked = true;
  requestAnimationFrame(() => {
    frameAsked = false;
    paint();
  });
}

function paint() {
  const dpr = window.devicePixelRatio || 1;
  const w = canvas.clientWidth;
  const h = canvas.clientHeight;
  if (canvas.width !== Math.round(w * dpr) || canvas.height !== Math.round(h * dpr)) {
    canvas.width = Math.round(w * dpr);
    canvas.height = Math.round(h * dpr);
  }
  const ctx = canvas.getContext('2d');
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  ctx.clearRect(0, 0, w, h);
  for (const layer of layers) layer.draw(ctx, view);
  state.frames += 1;
}

// -- the raster picture ------------------------------------------------------------------

let previewTimer = null;
let previewAbort = null;

function viewChanged() {
  redraw();
  clearTimeout(previewTimer);
  previewTimer = setTimeout(loadPreview, 150);
  writeHash();
}

// -- the address: view, points and settings, so a reload or a shared link shows the same

const FIELDS = { speed: 'speed', step: 'time-step', eps: 'epsilon', alt: 'alternatives' };
const xy = (p) => `${p[0].toFixed(2)},${p[1].toFixed(2)}`;

function writeHash() {
  if (!state.raster) return;
  const h = new URLSearchParams({ raster: state.raster, x: view.cx.toFixed(1),
    y: view.cy.toFixed(1), mpp: view.mpp.toPrecision(4) });
  if (state.start) h.set('start', xy(state.start));
  if (state.destination) h.set('dest', xy(state.destination));
  for (const [key, id] of Object.entries(FIELDS)) h.set(key, $(id).value);
  h.set('path', document.querySelector('input[name=path]:checked').value);
  if ($('reach').checked) h.set('reach', '1');
  if (!$('relief').checked) h.set('relief', '0');
  history.replaceState(null, '', `#${h}`);
}

function readPoint(text) {
  const parts = (text ?? '').split(',').map((v) => Number.parseFloat(v));
  return parts.length === 2 && parts.every(Number.isFinite) ? parts : null;
}

function readSettings(hash) {
  for (const [key, id] of Object.entries(FIELDS)) if (hash.has(key)) $(id).value = hash.get(key);
  const path = document.querySelector(`input[name=path][value="${hash.get('path')}"]`);
  if (path) path.checked = true;
  if (hash.has('reach')) $('reach').checked = hash.get('reach') === '1';
  if (hash.has('relief')) $('relief').checked = hash.get('relief') !== '0';
}

function overlapsRaster(bbox) {
  const b = state.meta.bounds;
  return bbox[2] > b[0] && bbox[0] < b[2] && bbox[3] > b[1] && bbox[1] < b[3];
}

async function loadPreview() {
  if (!state.meta) return;
  const bbox = view.bbox().map((v) => Math.round(v * 100) / 100);
  if (!overlapsRaster(bbox)) return; // nothing of the raster in view: nothing to ask for
  const dpr = window.devicePixelRatio || 1;
  const scale = Math.min(dpr, MAX_PREVIEW_PX / view.width, MAX_PREVIEW_PX / view.height);
  const width = Math.max(1, Math.floor(view.width * scale));
  previewAbort?.abort();
  previewAbort = new AbortController();
  const wantRelief = state.meta.has_elevation && $('relief').checked;
  try {
    const [image, shade] = await Promise.all([
      api.preview(state.raster, bbox, width, previewAbort.signal, state.scenario),
      wantRelief ? api.relief(state.raster, bbox, width, previewAbort.signal) : null]);
    terrain.set(image, bbox);
    relief.image = shade;
    relief.bbox = bbox;
    state.previews += 1;
    if (shade) state.reliefs += 1;
    redraw();
  } catch (err) {
    if (err.name !== 'AbortError') showErrors([err]);
  }
}

// -- errors and results ----------------------------------------------------------------

function showErrors(errors) {
  const box = $('error');
  const lines = [...new Set(errors.map((e) => (e instanceof api.ApiError
    ? `${e.detail} (${e.code})` : `${e}`)))];
  box.textContent = lines.join('\n');
  box.hidden = lines.length === 0;
}

function setText(id, text) { $(id).textContent = text; }

const RESULT_IDS = ['travel-time', 'length', 'cost', 'mean-resistance', 'waypoint-count',
  'resistance', 'speed-factor', 'step-distance', 'step-outcome'];

function showPoint(id, p, echo) {
  const dd = $(id);
  dd.textContent = p ? fmt.point(p) : '—';
  const lonLat = p && state.lonLat?.(...p);
  if (lonLat) dd.append(` (${fmt.lonLat(lonLat)})`);
  if (p && echo) {
    const line = document.createElement('div');
    line.className = 'cell';
    line.textContent = fmt.cell(echo);
    dd.append(line);
  }
}

function showPoints() {
  const echo = state.results.route ?? state.results.step;
  showPoint('start-text', state.start, echo?.start_cell);
  showPoint('destination-text', state.destination, echo?.destination_cell);
  for (const [id, p] of [['start-input', state.start], ['destination-input', state.destination]]) {
    if (document.activeElement !== $(id)) $(id).value = p ? xy(p).replace(',', ', ') : '';
  }
}

function travelTime(seconds) {
  return seconds == null ? '— (give a unit speed)' : fmt.seconds(seconds);
}

// Every route the service found, cheapest first (the first is the optimum drawn on top).
function showAlternatives(r) {
  const list = $('alternative-list');
  list.replaceChildren();
  (r?.alternatives ?? []).forEach((a, i) => {
    const item = document.createElement('li');
    const swatch = document.createElement('span');
    swatch.className = 'swatch line';
    swatch.style.background = i === 0 ? COLOURS.route
      : COLOURS.alternatives[(i - 1) % COLOURS.alternatives.length];
    const time = document.createElement('span');
    time.className = 'time';
    time.textContent = travelTime(a.travel_time_s);
    const shared = i === 0 ? 'the optimum'
      : `shares ${(100 * a.shared_share).toFixed(0)} % with a cheaper one`;
    item.append(swatch, time, ` · ${fmt.metres(a.length_m)} · ${shared}`);
    list.append(item);
  });
  setText('alternatives-note', r?.alternatives_note ?? '');
}

function showReach(answer) {
  const p = answer?.features[0]?.properties;
  const text = p ? `${fmt.area(p.area_m2)} in ${p.time_s} s (${p.cells} cells)` : '—';
  setText('reach-area', text);
  setText('reach-summary', p ? fmt.area(p.area_m2) : '—');
}

function showResults() {
  const { route: r, waypoints: w, step } = state.results;
  for (const id of RESULT_IDS) setText(id, '—');
  showAlternatives(r);
  showReach(state.results.reach);
  $('export-geojson').disabled = !r || !w;
  $('export-gpx').disabled = !r || !w;
  if (r) {
    setText('travel-time', travelTime(r.travel_time_s));
    setText('length', fmt.metres(r.length_m));
    setText('cost', fmt.metres(r.cost_m));
    setText('mean-resistance', fmt.fraction(r.mean_resistance));
  }
  if (w) setText('waypoint-count', `${w.waypoints.length} (tolerance ${w.epsilon_m} m)`);
  if (step) {
    setText('resistance', fmt.fraction(step.resistance));
    setText('speed-factor', fmt.fraction(step.speed_factor));
    setText('step-distance', `${fmt.metres(step.distance_m)} in ${step.time_s.toFixed(1)} s `
      + `(${step.mean_speed_mps.toFixed(2)} m/s, ${step.path.replace('_', '-')} path)`);
    let outcome = 'under way';
    if (step.reached_destination) outcome = 'reached the destination';
    else if (step.blocked) outcome = `stopped by NO-GO (${step.blocked_reason.replaceAll('_', ' ')})`;
    setText('step-outcome', outcome);
  }
  showPoints();
}

// 1..5 routes: anything else is put back in range in the form (the service would refuse
// the whole route request, and the main route with it).
const MAX_ALTERNATIVES = 5;
function alternativesWanted() {
  const field = $('alternatives');
  const asked = Number.parseFloat(field.value);
  if (!Number.isFinite(asked)) { // empty while being typed: one route meanwhile
    setText('alternatives-clamped', '');
    return 1;
  }
  const k = Math.min(MAX_ALTERNATIVES, Math.max(1, Math.round(asked)));
  setText('alternatives-clamped', k === asked ? ''
    : `${field.value} is out of range: ${k} asked (1–${MAX_ALTERNATIVES})`);
  field.value = String(k);
  return k;
}

function settings() {
  const number = (id) => Number.parseFloat($(id).value); // NaN goes as null: the API says why
  const alternativesCount = alternativesWanted();
  return {
    speed: number('speed'),
    timeStep: number('time-step'),
    epsilon: number('epsilon'),
    path: document.querySelector('input[name=path]:checked').value,
    alternatives: alternativesCount,
    reach: $('reach').checked,
  };
}

let querySeq = 0;
// The requests for the current points and settings, by name: the route figures once both
// points are set, the reach of one time step (in the raster's CRS) once the start is.
function requests(s) {
  const base = `rasters/${encodeURIComponent(state.raster)}`;
  const asked = {};
  const on = state.scenario ? { scenario: state.scenario } : {};
  if (state.destination) {
    const points = { start: state.start, destination: state.destination, ...on };
    const routeBody = { ...points, max_speed_mps: s.speed };
    if (s.alternatives !== 1) routeBody.alternatives = s.alternatives;
    asked.route = api.postJSON(`${base}/route`, routeBody);
    asked.waypoints = api.postJSON(`${base}/waypoints`,
      { ...points, max_speed_mps: s.speed, epsilon_m: s.epsilon });
    asked.step = api.postJSON(`${base}/resistance`, { ...points, max_speed_mps: s.speed,
      time_step_s: s.timeStep, path: s.path });
  }
  if (s.reach) {
    asked.reach = api.postJSON(`${base}/isochrone`, { point: state.start, ...on,
      max_speed_mps: s.speed, times_s: [s.timeStep], coordinates: 'map' });
  }
  return asked;
}

async function compute() {
  const s = settings();
  writeHash();
  if (!state.start || (!state.destination && !s.reach)) return;
  const seq = ++querySeq;
  state.computing = true;
  setText('status', 'computing…');
  const asked = requests(s);
  const answers = await Promise.allSettled(Object.values(asked));
  if (seq !== querySeq) return; // a newer request has taken over
  state.results = Object.fromEntries(Object.keys(asked).map((name, i) => [name,
    answers[i].status === 'fulfilled' ? answers[i].value : null]));
  const { route: r, waypoints: w, step } = state.results;
  showErrors(answers.filter((a) => a.status === 'rejected').map((a) => a.reason));
  alternatives.paths = (r?.alternatives ?? []).slice(1).map((a) => a.path);
  reach.geometry = state.results.reach?.features[0]?.geometry ?? null;
  route.path = r?.path ?? null;
  route.waypoints = w?.waypoints ?? null;
  route.straight = s.path === 'straight';
  route.reached = step?.position ?? null;
  route.blocked = step?.blocked_at ?? null;
  showResults();
  state.computing = false;
  state.computed += 1;
  state.computedAtFrame = state.frames; // painted once frames passes this
  setText('status', '');
  redraw();
}

function clearRoute() {
  querySeq += 1; // drop answers still on their way
  state.results = {};
  const { start, destination } = route;
  route.clear();
  Object.assign(route, { start, destination });
  alternatives.paths = [];
  reach.geometry = null;
  showErrors([]);
  showResults();
}

function setPoints(start, destination) {
  state.start = start;
  state.destination = start ? destination : null;
  route.start = state.start;
  route.destination = state.destination;
}

function place(sx, sy) {
  if (!state.meta) return;
  const p = view.screenToMap(sx, sy).map((v) => Math.round(v * 100) / 100);
  if (!state.start || state.destination) setPoints(p, null);
  else setPoints(state.start, p);
  clearRoute();
  redraw();
  compute();
}

// A point typed as "x, y" in the raster's CRS; empty clears it (and the destination with
// the start).
function typedPoint(which, text) {
  const p = text.trim() === '' ? null : readPoint(text.replace(/\s+/g, ''));
  if (text.trim() !== '' && !p) {
    showErrors([new api.ApiError(0, 'validation_error',
      `${which}: expected "x, y" in ${state.meta?.crs ?? "the raster's CRS"} (got "${text}")`)]);
    return;
  }
  if (which === 'start') setPoints(p, state.destination);
  else setPoints(state.start, p);
  clearRoute();
  redraw();
  compute();
}

// -- rasters -----------------------------------------------------------------------------

function fitLand() {
  view.fit(state.land ?? state.meta.bounds, state.meta.resolution, state.meta.bounds);
}

async function selectRaster(name, hash) {
  state.raster = name;
  state.meta = state.rasters.find((m) => m.name === name);
  state.lonLat = lonLatOf(state.meta.crs);
  setPoints(null, null);
  route.clear();
  clearRoute();
  terrain.clear();
  relief.clear();
  setText('pointer', ''); // the last raster's coordinates mean nothing here
  $('relief').disabled = !state.meta.has_elevation;
  $('relief-label').title = state.meta.has_elevation ? ''
    : `raster ${name} has no elevation layer`;
  terrain.bounds = state.meta.bounds;
  scale.visible = true;
  const restore = hash && hash.get('raster') === name;
  state.land = null;
  if (!(restore && hash.has('x'))) {
    try {
      // The main land (largest passable region) when the service says; else all land.
      state.land = state.meta.land_bounds ?? await api.passableBounds(name, NO_GO_RGB);
    } catch (err) {
      showErrors([err]);
    }
  }
  if (state.raster !== name) return; // another raster was chosen meanwhile
  await loadScenarios(name);
  fitLand();
  if (restore && hash.has('x')) {
    view.set(Number(hash.get('x')), Number(hash.get('y')), Number(hash.get('mpp')));
  }
  if (restore) setPoints(readPoint(hash.get('start')), readPoint(hash.get('dest')));
  viewChanged();
  loadPreview();
  showResults();
  compute();
}

// The raster's scenarios in the picker (none chosen: the raster as loaded).
async function loadScenarios(name) {
  const select = $('scenario');
  select.replaceChildren(new Option('none (the raster as loaded)', ''));
  state.scenario = null;
  obstacles.boxes = [];
  try {
    for (const s of await api.getJSON(`rasters/${encodeURIComponent(name)}/scenarios`)) {
      select.add(new Option(`${s.scenario} (${s.obstacle_count} obstacles${s.stale ? ', stale' : ''})`,
        s.scenario));
    }
  } catch (err) {
    showErrors([err]);
  }
}

// Choose a scenario: its preview, its obstacles' boxes, and every figure on it.
async function selectScenario(id) {
  state.scenario = id || null;
  obstacles.boxes = [];
  if (state.scenario) {
    try {
      const info = await api.getJSON(`rasters/${encodeURIComponent(state.raster)}/scenarios/`
        + encodeURIComponent(state.scenario));
      const [minx, , , maxy] = state.meta.bounds;
      const [rx, ry] = state.meta.resolution;
      obstacles.boxes = info.obstacles.filter((o) => o.changed?.window).map((o) => {
        const [r0, r1, c0, c1] = o.changed.window;
        return [minx + c0 * rx, maxy - r1 * ry, minx + c1 * rx, maxy - r0 * ry];
      });
    } catch (err) {
      showErrors([err]);
    }
  }
  loadPreview();
  compute();
}

async function init() {
  const hash = new URLSearchParams(location.hash.slice(1));
  readSettings(hash);
  try {
    state.rasters = await api.getJSON('rasters');
  } catch (err) {
    showErrors([err]);
    return;
  }
  showErrors([]);
  const select = $('raster');
  select.replaceChildren();
  for (const meta of state.rasters) select.add(new Option(`${meta.name} (${meta.crs})`, meta.name));
  const wanted = state.rasters.some((m) => m.name === hash.get('raster')) ? hash.get('raster')
    : state.rasters[0]?.name;
  if (wanted) {
    select.value = wanted;
    await selectRaster(wanted, hash);
  }
  state.ready = true;
}

// -- export --------------------------------------------------------------------------------

// The route and its way points in lon/lat, asked again with format "geojson".
async function exportRoute(kind) {
  const s = settings();
  const base = `rasters/${encodeURIComponent(state.raster)}`;
  const body = { start: state.start, destination: state.destination, max_speed_mps: s.speed,
    format: 'geojson' };
  try {
    const [r, w] = await Promise.all([api.postJSON(`${base}/route`, body),
      api.postJSON(`${base}/waypoints`, { ...body, epsilon_m: s.epsilon })]);
    const name = `${state.raster} route`;
    const file = kind === 'gpx'
      ? { filename: `${state.raster}-route.gpx`, text: files.gpx(r, w, name),
        type: 'application/gpx+xml' }
      : { filename: `${state.raster}-route.geojson`,
        text: JSON.stringify(files.geojson(r, w), null, 1), type: 'application/geo+json' };
    state.exported = file;
    files.download(file.filename, file.text, file.type);
  } catch (err) {
    showErrors([err]);
  }
}

// -- events ------------------------------------------------------------------------------

// The marker (start or destination) under a screen point, if any.
function markerAt(sx, sy) {
  const reach = 10 * markerScale(view) + 4;
  for (const which of ['destination', 'start']) {
    const p = state[which];
    if (!p) continue;
    const [mx, my] = view.mapToScreen(...p);
    if (Math.hypot(mx - sx, my - sy) <= reach) return which;
  }
  return null;
}

let drag = null;
let dragTimer = null;
canvas.addEventListener('pointerdown', (e) => {
  drag = { x: e.offsetX, y: e.offsetY, moved: false, marker: markerAt(e.offsetX, e.offsetY) };
  canvas.setPointerCapture(e.pointerId);
});

function showPointer(sx, sy) {
  const [x, y] = view.screenToMap(sx, sy);
  const lonLat = state.lonLat?.(x, y);
  setText('pointer', `${x.toFixed(0)}, ${y.toFixed(0)} (${state.meta.crs})`
    + (lonLat ? ` · ${fmt.lonLat(lonLat)}` : ''));
}

// Dragging a marker moves it and plans again as it moves (at most every 250 ms; the
// service's answers to positions passed over are dropped).
function dragMarker(e) {
  const p = view.screenToMap(e.offsetX, e.offsetY).map((v) => Math.round(v * 100) / 100);
  if (drag.marker === 'start') setPoints(p, state.destination);
  else setPoints(state.start, p);
  showPoints();
  redraw();
  if (!dragTimer) {
    dragTimer = setTimeout(() => { dragTimer = null; compute(); }, 250);
  }
}

canvas.addEventListener('pointermove', (e) => {
  if (state.meta) showPointer(e.offsetX, e.offsetY);
  if (!drag) return;
  if (drag.marker) {
    if (!drag.moved && Math.hypot(e.offsetX - drag.x, e.offsetY - drag.y) < 3) return;
    drag.moved = true;
    canvas.classList.add('dragging');
    dragMarker(e);
    return;
  }
  const dx = e.offsetX - drag.x;
  const dy = e.offsetY - drag.y;
  if (!drag.moved && Math.hypot(dx, dy) < 4) return;
  drag.moved = true;
  canvas.classList.add('dragging');
  view.panBy(dx, dy);
  drag.x = e.offsetX;
  drag.y = e.offsetY;
  viewChanged();
});
canvas.addEventListener('pointerup', (e) => {
  if (drag && !drag.moved) place(e.offsetX, e.offsetY);
  else if (drag?.marker) {
    clearTimeout(dragTimer);
    dragTimer = null;
    compute();
  }
  drag = null;
  canvas.classList.remove('dragging');
});
canvas.addEventListener('pointercancel', () => { drag = null; });
canvas.addEventListener('wheel', (e) => {
  e.preventDefault();
  view.zoomAt(e.offsetX, e.offsetY, e.deltaY < 0 ? 1.25 : 1 / 1.25);
  viewChanged();
}, { passive: false });
$('zoom-in').addEventListener('click', () => { view.zoomAt(view.width / 2, view.height / 2, 1.5); viewChanged(); });
$('zoom-out').addEventListener('click', () => { view.zoomAt(view.width / 2, view.height / 2, 1 / 1.5); viewChanged(); });
$('zoom-fit').addEventListener('click', () => {
  if (state.meta) fitLand();
  viewChanged();
});
$('raster').addEventListener('change', (e) => selectRaster(e.target.value, null));
$('scenario').addEventListener('change', (e) => selectScenario(e.target.value));
$('start-input').addEventListener('change', (e) => typedPoint('start', e.target.value));
$('destination-input').addEventListener('change', (e) => typedPoint('destination', e.target.value));
$('relief').addEventListener('change', () => {
  relief.clear();
  writeHash();
  loadPreview();
  redraw();
});
$('export-geojson').addEventListener('click', () => exportRoute('geojson'));
$('export-gpx').addEventListener('click', () => exportRoute('gpx'));
$('token').value = api.getToken();
$('token').addEventListener('change', (e) => {
  api.setToken(e.target.value);
  if (state.ready) compute(); else init();
});
const NOT_SETTINGS = new Set(['raster', 'scenario', 'token', 'relief', 'start-input',
  'destination-input']);
$('settings').addEventListener('change', (e) => {
  if (!NOT_SETTINGS.has(e.target.id)) compute();
});
$('settings').addEventListener('submit', (e) => { e.preventDefault(); compute(); });
new ResizeObserver(() => viewChanged()).observe(canvas);

init();
