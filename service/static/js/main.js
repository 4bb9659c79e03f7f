// The map page: wires the form, the canvas and the API together.
// State lives in `state`; window.costMap exposes it (and the view) to tests and to curious
// users in the console.

import * as api from './api.js';
import * as fmt from './format.js';
import {
  AlternativesLayer, COLOURS, ReachLayer, RouteLayer, ScaleLayer, TerrainLayer,
} from './layers.js';
import { View } from './view.js';

const $ = (id) => document.getElementById(id);
const canvas = $('canvas');
const view = new View(canvas);
const terrain = new TerrainLayer();
const route = new RouteLayer();
const alternatives = new AlternativesLayer();
const reach = new ReachLayer();
const layers = [terrain, reach, alternatives, route, new ScaleLayer()]; // bottom to top

const MAX_PREVIEW_PX = 4096; // the service's limit on a picture side
const state = {
  rasters: [],
  raster: null,
  meta: null,
  start: null,
  destination: null,
  results: {},
  computing: false,
  computed: 0, // how many computations have finished (tests wait on it)
  previews: 0, // how many previews have been drawn
  frames: 0, // how many times the canvas has been painted
  computedAtFrame: 0,
  ready: false,
};
window.costMap = {
  view, state, layers,
  mapToScreen: (x, y) => view.mapToScreen(x, y),
  screenToMap: (sx, sy) => view.screenToMap(sx, sy),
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
  const h = new URLSearchParams({ raster: state.raster ?? '', x: view.cx.toFixed(1),
    y: view.cy.toFixed(1), mpp: view.mpp.toPrecision(4) });
  history.replaceState(null, '', `#${h}`);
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
  try {
    const image = await api.preview(state.raster, bbox, width, previewAbort.signal);
    terrain.set(image, bbox);
    state.previews += 1;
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

function showPoint(id, xy, echo) {
  const dd = $(id);
  dd.textContent = xy ? fmt.point(xy) : '—';
  if (xy && echo) {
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
    swatch.className = 'swatch alternative';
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
  setText('reach-area', p ? `${fmt.area(p.area_m2)} in ${p.time_s} s (${p.cells} cells)` : '—');
}

function showResults() {
  const { route: r, waypoints: w, step } = state.results;
  for (const id of RESULT_IDS) setText(id, '—');
  showAlternatives(r);
  showReach(state.results.reach);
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

function settings() {
  const number = (id) => Number.parseFloat($(id).value); // NaN goes as null: the API says why
  return {
    speed: number('speed'),
    timeStep: number('time-step'),
    epsilon: number('epsilon'),
    path: document.querySelector('input[name=path]:checked').value,
    alternatives: number('alternatives'),
    reach: $('reach').checked,
  };
}

let querySeq = 0;
// The requests for the current points and settings, by name: the route figures once both
// points are set, the reach of one time step (in the raster's CRS) once the start is.
function requests(s) {
  const base = `rasters/${encodeURIComponent(state.raster)}`;
  const asked = {};
  if (state.destination) {
    const points = { start: state.start, destination: state.destination };
    const routeBody = { ...points, max_speed_mps: s.speed };
    if (s.alternatives !== 1) routeBody.alternatives = s.alternatives; // NaN: the API says why
    asked.route = api.postJSON(`${base}/route`, routeBody);
    asked.waypoints = api.postJSON(`${base}/waypoints`,
      { ...points, max_speed_mps: s.speed, epsilon_m: s.epsilon });
    asked.step = api.postJSON(`${base}/resistance`, { ...points, max_speed_mps: s.speed,
      time_step_s: s.timeStep, path: s.path });
  }
  if (s.reach) {
    asked.reach = api.postJSON(`${base}/isochrone`, { point: state.start,
      max_speed_mps: s.speed, times_s: [s.timeStep], coordinates: 'map' });
  }
  return asked;
}

async function compute() {
  const s = settings();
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

function place(sx, sy) {
  if (!state.meta) return;
  const p = view.screenToMap(sx, sy).map((v) => Math.round(v * 100) / 100);
  if (!state.start || state.destination) {
    state.start = p;
    state.destination = null;
  } else {
    state.destination = p;
  }
  route.start = state.start;
  route.destination = state.destination;
  clearRoute();
  redraw();
  compute();
}

// -- rasters -----------------------------------------------------------------------------

function selectRaster(name, hash) {
  state.raster = name;
  state.meta = state.rasters.find((m) => m.name === name);
  state.start = null;
  state.destination = null;
  route.clear();
  clearRoute();
  terrain.clear();
  terrain.bounds = state.meta.bounds;
  view.fit(state.meta.bounds, state.meta.resolution);
  if (hash && hash.get('raster') === name && hash.has('x')) {
    view.set(Number(hash.get('x')), Number(hash.get('y')), Number(hash.get('mpp')));
  }
  viewChanged();
  loadPreview();
}

async function init() {
  const hash = new URLSearchParams(location.hash.slice(1));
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
    selectRaster(wanted, hash);
  }
  state.ready = true;
}

// -- events ------------------------------------------------------------------------------

let drag = null;
canvas.addEventListener('pointerdown', (e) => {
  drag = { x: e.offsetX, y: e.offsetY, moved: false };
  canvas.setPointerCapture(e.pointerId);
});
canvas.addEventListener('pointermove', (e) => {
  if (state.meta) {
    const [x, y] = view.screenToMap(e.offsetX, e.offsetY);
    setText('pointer', `${x.toFixed(0)}, ${y.toFixed(0)} (${state.meta.crs})`);
  }
  if (!drag) return;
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
  if (state.meta) view.fit(state.meta.bounds, state.meta.resolution);
  viewChanged();
});
$('raster').addEventListener('change', (e) => selectRaster(e.target.value, null));
$('token').value = api.getToken();
$('token').addEventListener('change', (e) => {
  api.setToken(e.target.value);
  if (state.ready) compute(); else init();
});
$('settings').addEventListener('change', (e) => {
  if (e.target.id !== 'raster' && e.target.id !== 'token') compute();
});
$('settings').addEventListener('submit', (e) => { e.preventDefault(); compute(); });
new ResizeObserver(() => viewChanged()).observe(canvas);

init();
