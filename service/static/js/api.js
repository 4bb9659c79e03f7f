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
export async function preview(raster, bbox, width, signal) {
  const query = new URLSearchParams({ bbox: bbox.join(','), width: String(width), legend: 'false' });
  const response = await send(`rasters/${encodeURIComponent(raster)}/preview.png?${query}`, { signal });
  return createImageBitmap(await response.blob());
}
