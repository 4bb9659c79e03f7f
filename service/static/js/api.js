// The page's only way to the service: the public HTTP API, as curl would use it.
// Every failure becomes an ApiError carrying the service's own {code, detail}.

export class ApiError extends Error {
  constructor(status, code, detail) {
    super(detail);
    this.status = status;
    this.code = code;
    this.detail = detail;
  }
}

async function failure(response) {
  let code = 'http_error';
  let detail = `HTTP ${response.status} ${response.statusText}`;
  try {
    const body = await response.json();
    code = body.code ?? code;
    detail = body.detail ?? detail;
  } catch (_) {
    // not a JSON error body: keep the status line
  }
  return new ApiError(response.status, code, detail);
}

// The bearer token, when the service was started with COSTRASTERKIT_TOKEN. Kept for
// this browser tab only (sessionStorage), sent only to this page's own service.
const TOKEN_KEY = 'costrasterkit-token';
let token = sessionStorage.getItem(TOKEN_KEY) || '';

export function getToken() { return token; }

export function setToken(value) {
  token = value.trim();
  if (token) sessionStorage.setItem(TOKEN_KEY, token);
  else sessionStorage.removeItem(TOKEN_KEY);
}

async function send(path, options = {}) {
  let response;
  if (token) options = { ...options, headers: { ...(options.headers || {}), authorization: `Bearer ${token}` } };
  try {
    response = await fetch(path, options);
  } catch (err) {
    if (err.name === 'AbortError') throw err;
    throw new ApiError(0, 'unreachable', `the service did not answer (${err.message})`);
  }
  if (!response.ok) throw await failure(response);
  return response;
}

export async function getJSON(path) {
  return (await send(path)).json();
}

export async function postJSON(path, body) {
  const options = {
    method: 'POST',
    headers: { 'content-type': 'application/json' },
    body: JSON.stringify(body),
  };
  return (await send(path, options)).json();
}

// GET /rasters/{name}/preview.png for a bbox, as an ImageBitmap.
export async function preview(raster, bbox, width, signal, scenario = null) {
  const query = new URLSearchParams({ bbox: bbox.join(','), width: String(width), legend: 'false' });
  if (scenario) query.set('scenario', scenario); // the raster as the scenario changes it
  const response = await send(`rasters/${encodeURIComponent(raster)}/preview.png?${query}`, { signal });
  return createImageBitmap(await response.blob());
}

// GET /rasters/{name}/relief.png (shaded relief) for a bbox, as an ImageBitmap.
export async function relief(raster, bbox, width, signal) {
  const query = new URLSearchParams({ bbox: bbox.join(','), width: String(width) });
  const response = await send(`rasters/${encodeURIComponent(raster)}/relief.png?${query}`, { signal });
  return createImageBitmap(await response.blob());
}

// The bbox [minx, miny, maxx, maxy] of the raster's passable (not NO-GO) ground, read
// from a preview of the whole raster `width` pixels wide: a pixel shows the dearest cell
// it covers, so the box is exact to one preview pixel (inwards at most). null when the
// raster is all NO-GO.
export async function passableBounds(raster, noGoRgb, width = 1024) {
  const query = new URLSearchParams({ width: String(width), legend: 'false' });
  const response = await send(`rasters/${encodeURIComponent(raster)}/preview.png?${query}`);
  const bbox = response.headers.get('x-bbox').split(',').map(Number);
  const image = await createImageBitmap(await response.blob());
  const canvas = new OffscreenCanvas(image.width, image.height);
  const ctx = canvas.getContext('2d');
  ctx.drawImage(image, 0, 0);
  const { data } = ctx.getImageData(0, 0, image.width, image.height);
  let [c0, r0, c1, r1] = [Infinity, Infinity, -1, -1];
  for (let r = 0; r < image.height; r += 1) {
    for (let c = 0; c < image.width; c += 1) {
      const i = 4 * (r * image.width + c);
      const noGo = data[i] === noGoRgb[0] && data[i + 1] === noGoRgb[1]
        && data[i + 2] === noGoRgb[2];
      if (data[i + 3] === 0 || noGo) continue;
      if (c < c0) c0 = c;
      if (c > c1) c1 = c;
      if (r < r0) r0 = r;
      r1 = r;
    }
  }
  if (c1 < 0) return null;
  const px = (bbox[2] - bbox[0]) / image.width;
  const py = (bbox[3] - bbox[1]) / image.height;
  return [bbox[0] + c0 * px, bbox[3] - (r1 + 1) * py, bbox[0] + (c1 + 1) * px, bbox[3] - r0 * py];
}
